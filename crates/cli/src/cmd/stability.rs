//! `tautline stability`: the paper's GUUB conditions (14)-(17) and the exact linear stability of
//! the loop about hover (rightmost characteristic roots, spectral abscissa, delay margin).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, anyhow};
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_model::scenario::Scenario;
use tautline_stability::guub;
use tautline_stability::report::describe_delay_margin;
use tautline_stability::{
    C64, CertificateBox, CertificateOptions, CertificateReport, FeasibilityReport, GuubReport,
    LinearLoop, LoopGains, RootOptions, StabilityError, StabilityReport, ValidGuubSettings,
    analyse, certify, plot_roots, plot_stability_map, stability_map,
};
use tautline_tune::objective::{guub_settings, linear_loop, rtdc_gain_box};

use super::{CmdError, CmdResult, ControllerArgs, bad, output};

/// Options of `tautline stability`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario name in fixtures/scenarios (e.g. table2, cable-20m) or a path to a JSON file.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,
    #[command(flatten)]
    pub gains: ControllerArgs,
    /// Chebyshev collocation nodes N (the report also checks 2N).
    #[arg(long, value_name = "N", default_value_t = 24)]
    pub nodes: usize,
    /// Also run the feasibility search of (14)-(17) over the scenario's RTDC search box.
    #[arg(long)]
    pub feasibility: bool,
    /// Write roots.svg and stability_map.svg into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also certify the loop for every plant delay in LO..HI seconds (tau_max held; RTDC needs
    /// HI <= tau_max): proven decay at least at --margin, or why not.
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub delay_range: Option<String>,
    /// With --delay-range: every frozen coupling g in LO..HI (default: the scenario's offset g0).
    #[arg(
        long,
        value_name = "LO,HI",
        allow_hyphen_values = true,
        requires = "delay_range"
    )]
    pub g_range: Option<String>,
    /// With --delay-range: the decay rate to certify, 1/s (default: the scenario's
    /// tuning.stability_constraint.min_decay_rate_1_s when the constraint is enabled, else 0).
    #[arg(
        long,
        value_name = "RATE",
        allow_hyphen_values = true,
        requires = "delay_range"
    )]
    pub margin: Option<String>,
    /// Print one JSON object to stdout instead of a text summary.
    #[arg(long)]
    pub json: bool,
}

/// `LO,HI` of `flag`: two finite numbers, `LO <= HI`, `LO >= 0` (`> 0` when `positive`).
fn parse_range(flag: &str, text: &str, positive: bool) -> Result<[f64; 2], CmdError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [lo, hi] = parts.as_slice() else {
        return Err(bad(anyhow!(
            "{flag} {text}: expected two numbers LO,HI separated by a comma"
        )));
    };
    let num = |v: &str| -> Result<f64, CmdError> {
        let x: f64 = v
            .parse()
            .map_err(|_| bad(anyhow!("{flag} {text}: `{v}` is not a number")))?;
        if !x.is_finite() {
            return Err(bad(anyhow!("{flag} {text}: `{v}` is not finite")));
        }
        Ok(x)
    };
    let (lo, hi) = (num(lo)?, num(hi)?);
    if positive && lo <= 0.0 {
        return Err(bad(anyhow!("{flag} {text}: LO = {lo} must be > 0")));
    }
    if lo < 0.0 {
        return Err(bad(anyhow!("{flag} {text}: LO = {lo} must be >= 0")));
    }
    if lo > hi {
        return Err(bad(anyhow!("{flag} {text}: LO = {lo} > HI = {hi}")));
    }
    Ok([lo, hi])
}

/// The certificate's box from the flags, validated (exit 2 naming the flag and the value).
fn certificate_box(
    args: &Args,
    lp: &LinearLoop,
    default_margin: f64,
) -> Result<Option<CertificateBox>, CmdError> {
    let Some(d) = &args.delay_range else {
        return Ok(None);
    };
    let tau = parse_range("--delay-range", d, false)?;
    if matches!(lp.controller, LoopGains::Rtdc(_)) && tau[1] > lp.delays.tau_max_s {
        return Err(bad(anyhow!(
            "--delay-range {d}: HI = {} s exceeds the scenario's tau_max = {} s; RTDC is designed for tau <= tau_max (the window it knows), so a larger plant delay is refused",
            tau[1],
            lp.delays.tau_max_s
        )));
    }
    let g = match &args.g_range {
        Some(t) => parse_range("--g-range", t, true)?,
        None => [lp.g0, lp.g0],
    };
    let margin = match &args.margin {
        Some(t) => {
            let m: f64 = t
                .trim()
                .parse()
                .map_err(|_| bad(anyhow!("--margin {t}: not a number")))?;
            if !(m.is_finite() && m >= 0.0) {
                return Err(bad(anyhow!("--margin {t}: must be finite and >= 0")));
            }
            m
        }
        None => default_margin,
    };
    Ok(Some(CertificateBox {
        tau_s: tau,
        g,
        margin,
    }))
}

/// Below this bound (1/s) on the roots near `s = 0` ([`LinearLoop::small_root_radius`]) the
/// rightmost roots cannot be told apart in double precision.
const ROOT_RESOLUTION_1_S: f64 = 1e-6;

/// The failure of the root computation as the user sees it. Gains that leave the loop open
/// (`K = 0`, `K1 = 0`) or so nearly open that every rightmost root lies within
/// [`ROOT_RESOLUTION_1_S`] of `s = 0` are inside the parameters' range, but the root finder cannot
/// confirm a root of such a cluster: they are refused as input (exit 2) with the reason and what
/// is known exactly. Any other failure is a failure of the analysis (exit 1).
fn degenerate(lp: &LinearLoop, params: &str, e: StabilityError) -> CmdError {
    if !matches!(e, StabilityError::NoRoots { .. }) {
        return CmdError::Failed(e.into());
    }
    let radius = lp.small_root_radius();
    let exact = match lp.controller {
        LoopGains::Rtdc(g) if lp.is_open() => Some(format!(
            "with K = 0 the controller's output stays 0 and the loop is open: chi(s) = s^3 (s + gamma), roots s = 0 ({}){}",
            if g.gamma == 0.0 {
                "four times"
            } else {
                "three times"
            },
            if g.gamma == 0.0 {
                String::new()
            } else {
                format!(" and s = -gamma = {}", significant(-g.gamma, 6))
            }
        )),
        LoopGains::Rc(g) if lp.is_open() => Some(format!(
            "with K1 = 0 the controller's output stays 0 and the loop is open: chi(s) = s^3 (K2 s + 1), roots s = 0 (three times){}",
            if g.k2 > 0.0 {
                format!(" and s = -1/K2 = {}", significant(-1.0 / g.k2, 6))
            } else {
                String::new()
            }
        )),
        _ if radius < ROOT_RESOLUTION_1_S => Some(format!(
            "the gains are so small that every rightmost characteristic root lies within {radius:.1e} 1/s of s = 0"
        )),
        _ => None,
    };
    match exact {
        Some(why) => CmdError::BadInput(anyhow!(
            "--params {params} ({}): {why}; such a root cluster cannot be resolved by the root finder ({e}), so the loop is not analysed: it is not asymptotically stable (a root at s = 0){}",
            lp.controller.name(),
            if lp.is_open() {
                ""
            } else {
                " or within that distance of it"
            }
        )),
        None => CmdError::Failed(e.into()),
    }
}

/// The validated inputs of one analysis.
struct Inputs {
    scenario: Scenario,
    lp: LinearLoop,
    opts: RootOptions,
    gs: ValidGuubSettings,
    cert_box: Option<CertificateBox>,
}

/// Reads and validates every input, in the order the errors are reported, and checks the output
/// folder.
fn parse_inputs(args: &Args) -> Result<Inputs, CmdError> {
    // One parser and one scenario mapping for every subcommand and the tuner.
    let (_, spec) = args.gains.parse()?;
    let scenario = fixtures::load_scenario(&args.scenario).map_err(bad)?;
    let lp = linear_loop(&scenario, &spec).map_err(bad)?;
    if !(2..=400).contains(&args.nodes) {
        return Err(bad(anyhow!("--nodes: {} is not in 2..=400", args.nodes)));
    }
    let opts = RootOptions {
        nodes: args.nodes,
        ..RootOptions::default()
    };
    let gs = guub_settings(&scenario).map_err(bad)?;
    let sc = &scenario.tuning.stability_constraint;
    let default_margin = if sc.enabled {
        sc.min_decay_rate_1_s
    } else {
        0.0
    };
    let cert_box = certificate_box(args, &lp, default_margin)?;
    if let Some(dir) = &args.out {
        output::check_out_dir(dir)?;
    }
    Ok(Inputs {
        scenario,
        lp,
        opts,
        gs,
        cert_box,
    })
}

/// The certificate over `cert_box`, when --delay-range is given.
fn certificate(
    lp: &LinearLoop,
    cert_box: Option<&CertificateBox>,
    opts: RootOptions,
) -> Result<Option<CertificateReport>, CmdError> {
    let Some(b) = cert_box else {
        return Ok(None);
    };
    let report = certify(
        lp,
        b,
        &CertificateOptions {
            roots: opts,
            ..CertificateOptions::default()
        },
    )
    .map_err(bad)?;
    Ok(Some(report))
}

/// Writes roots.svg and stability_map.svg into `dir` through a staging folder; returns the
/// files written.
fn write_plots(
    dir: &Path,
    lp: &LinearLoop,
    report: &StabilityReport,
) -> Result<Vec<PathBuf>, CmdError> {
    let delays = lp.delays;
    let failed = |e: StabilityError| CmdError::Failed(e.into());
    let staging = output::Staging::new(dir)?;
    let mut files = Vec::new();
    let roots: Vec<C64> = report
        .rightmost_roots
        .iter()
        .map(|z| C64::new(z[0], z[1]))
        .collect();
    let p = staging.path().join("roots.svg");
    plot_roots(
        &p,
        &roots,
        &format!("{} rightmost roots", report.controller),
    )
    .map_err(failed)?;
    files.push(p);
    let mut tau_hi = 2.0 * delays.tau_max_s.max(delays.tau_s);
    if let Some(m) = report.delay_margin_s {
        tau_hi = tau_hi.max((1.5 * m).min(10.0 * delays.tau_max_s));
    }
    let map_opts = RootOptions {
        nodes: 16,
        ..RootOptions::default()
    };
    let map = stability_map(lp, &map_opts, tau_hi, 3.0, 25, 20).map_err(failed)?;
    let p = staging.path().join("stability_map.svg");
    plot_stability_map(
        &p,
        &map,
        Some((delays.tau_s, 1.0)),
        "spectral abscissa sign (blue stable, red unstable)",
    )
    .map_err(failed)?;
    files.push(p);
    staging.commit(&files)
}

/// The `--json` object: the report, with the feasibility and the certificate when computed.
fn json_value(
    report: &StabilityReport,
    feas: Option<&FeasibilityReport>,
    cert: Option<&CertificateReport>,
) -> Result<serde_json::Value, CmdError> {
    let mut v = serde_json::to_value(report)
        .context("serialising the report")
        .map_err(CmdError::Failed)?;
    if let Some(f) = feas {
        v["feasibility"] = serde_json::to_value(f)
            .context("serialising the feasibility report")
            .map_err(CmdError::Failed)?;
    }
    if let Some(c) = cert {
        v["certificate"] = serde_json::to_value(&c.certificate)
            .context("serialising the certificate")
            .map_err(CmdError::Failed)?;
        v["certificate_evidence"] = serde_json::to_value(&c.evidence)
            .context("serialising the certificate")
            .map_err(CmdError::Failed)?;
    }
    Ok(v)
}

/// The text summary's head: the loop, the spectral abscissa, the delay margin and the rightmost
/// roots.
fn summary_lines(scenario: &Scenario, lp: &LinearLoop, r: &StabilityReport) -> Vec<String> {
    let delays = lp.delays;
    let g0 = lp.g0;
    let mut lines = vec![
        format!(
            "{} on scenario {}: tau = {} s{}, g0 = {g0}",
            r.controller,
            scenario.name,
            delays.tau_s,
            // Only RTDC's window uses tau_max; RC's loop has the input delay alone.
            if r.controller == "rtdc" {
                format!(", tau_max = {} s", delays.tau_max_s)
            } else {
                String::new()
            }
        ),
        format!(
            "spectral abscissa {:.6} 1/s -> {} (N = {}: {:.3e}, 2N: {:.3e})",
            r.spectral_abscissa,
            if r.stable { "stable" } else { "NOT stable" },
            r.convergence.nodes,
            r.convergence.abscissa_n,
            r.convergence.abscissa_2n
        ),
        format!(
            "delay margin: {}{}",
            describe_delay_margin(
                r.stable,
                r.delay_margin_s,
                r.crossing_below_s,
                r.crossing_above_s,
                r.input.delays.tau_s,
                6
            ),
            match (r.delay_margin_s, r.crossing_frequency_rad_s) {
                (Some(t), Some(w)) => format!("; first crossing at tau = {t:.6} s, {w:.6} rad/s"),
                _ => String::new(),
            }
        ),
        "rightmost roots (re, im, |chi|/scale):".to_owned(),
    ];
    for d in r.roots.iter().take(6) {
        lines.push(format!(
            "  {:+.6} {:+.6}i  {:.1e}",
            d.re, d.im, d.char_residual
        ));
    }
    lines
}

/// The conditions (14)-(17) in words: the verdict, each margin, theta1, theta2 and the penalty.
fn guub_lines(g: &GuubReport, gs: &ValidGuubSettings) -> Vec<String> {
    let mut lines = vec![format!(
        "GUUB (14)-(17), g in [{:.3}, {:.3}]: {}",
        gs.get().g_lo,
        gs.get().g_hi,
        if g.all_hold {
            "all hold"
        } else {
            "NOT all hold"
        }
    )];
    for m in &g.margins {
        lines.push(format!(
            "  {}: lhs {} rhs {} margin {} {}{}",
            m.name,
            significant(m.lhs, 5),
            significant(m.rhs, 5),
            significant(m.margin, 5),
            if m.holds { "holds" } else { "fails" },
            if m.rhs_infinite {
                " (rhs infinite at this point: cannot hold)"
            } else {
                ""
            }
        ));
    }
    // A capped term is the cap that keeps the penalty finite, not a distance: say so.
    let capped: Vec<&str> = g
        .margins
        .iter()
        .zip(&g.penalty_terms)
        .filter(|(_, t)| t.is_capped())
        .map(|(m, _)| m.name)
        .collect();
    let penalty = if capped.is_empty() {
        significant(g.penalty, 5)
    } else {
        format!(
            "{} (capped: {} infinite, each adds the cap {}; from the finite violations {})",
            significant(g.penalty, 5),
            capped.join(", "),
            significant(guub::PENALTY_FLOOR + f64::MAX.ln_1p(), 5),
            significant(g.penalty_finite_part, 5)
        )
    };
    lines.push(format!(
        "  theta1 {}, theta2 {}, penalty {}",
        significant(g.theta1, 5),
        significant(g.theta2, 5),
        penalty
    ));
    lines
}

/// The feasibility search of (14)-(17) in one line; `controller` is the analysed loop's.
fn feasibility_line(f: &FeasibilityReport, controller: &str) -> String {
    format!(
        "feasibility of (14)-(17) over the scenario's RTDC search box{}: {}; largest smallest margin found {:.4} at (alpha, beta, gamma, k) = ({}, {}, {}, {}); smallest total violation found {:.4}; analytic: sup(gamma - (gamma-g)^2/2) = {} <= {} -> {}",
        if controller == "rtdc" {
            ""
        } else {
            " (these are RTDC's conditions, whatever --controller says)"
        },
        if f.satisfiable {
            "SATISFIABLE"
        } else {
            "never all hold"
        },
        f.best_min_margin,
        f.best_min_margin_at.alpha,
        f.best_min_margin_at.beta,
        f.best_min_margin_at.gamma,
        f.best_min_margin_at.k,
        f.min_total_violation,
        f.analytic.sup_gamma_term,
        f.analytic.required,
        if f.analytic.impossible {
            "impossible"
        } else {
            "not excluded"
        }
    )
}

/// Runs the analysis. All inputs are read and validated before anything is written.
pub fn run(args: Args) -> CmdResult {
    let Inputs {
        scenario,
        lp,
        opts,
        gs,
        cert_box,
    } = parse_inputs(&args)?;
    let report =
        analyse(&lp, &opts, Some(&gs)).map_err(|e| degenerate(&lp, &args.gains.params, e))?;
    let cert = certificate(&lp, cert_box.as_ref(), opts)?;
    let feas = if args.feasibility {
        Some(guub::feasibility(&rtdc_gain_box(&scenario), &gs).map_err(bad)?)
    } else {
        None
    };
    let written = match &args.out {
        Some(dir) => write_plots(dir, &lp, &report)?,
        None => Vec::new(),
    };

    let mut stdout = std::io::stdout().lock();
    let io = |e: std::io::Error| CmdError::Failed(anyhow!(e).context("writing to stdout"));
    if args.json {
        let v = json_value(&report, feas.as_ref(), cert.as_ref())?;
        let text = serde_json::to_string_pretty(&v)
            .context("serialising the report")
            .map_err(CmdError::Failed)?;
        writeln!(stdout, "{text}").map_err(io)?;
        return Ok(());
    }
    let mut lines = summary_lines(&scenario, &lp, &report);
    if let Some(g) = &report.guub {
        lines.extend(guub_lines(g, &gs));
    }
    if let Some(f) = &feas {
        lines.push(feasibility_line(f, report.controller));
    }
    if let Some(c) = &cert {
        lines.extend(describe_certificate(c));
    }
    for p in &written {
        lines.push(format!("wrote {}", p.display()));
    }
    for l in lines {
        writeln!(stdout, "{l}").map_err(io)?;
    }
    Ok(())
}

/// The certificate in words: the box, the verdict (proven, refused with a witness, or undecided
/// with the reasons), and the worst abscissa found (sampled).
fn describe_certificate(r: &CertificateReport) -> Vec<String> {
    let c = &r.certificate;
    let b = &r.evidence.region;
    let mut lines = vec![format!(
        "certificate: tau in [{}, {}] s, frozen g in [{}, {}], decay rate >= {} 1/s: {}",
        b.tau_s[0],
        b.tau_s[1],
        b.g[0],
        b.g[1],
        c.margin,
        if c.certified {
            "CERTIFIED (proven: no root crosses Re s = -margin anywhere in the box, none right of it at the anchor)"
        } else if c.undecided.is_empty() {
            "NOT certified (a confirmed root on or right of the line)"
        } else {
            "NOT certified (undecided, see below)"
        }
    )];
    if let (Some(a), Some(t), Some(g)) = (c.worst_abscissa, c.at_tau_s, c.at_g) {
        lines.push(format!(
            "  worst spectral abscissa found {a:.6} 1/s at tau = {t:.6} s, g = {g:.6} (sampled: the largest found, not a proven maximum)"
        ));
    }
    if let Some(w) = &r.evidence.witness {
        lines.push(format!(
            "  witness: root {:+.6} {:+.6}i at tau = {:.6} s, g = {:.6}",
            w.root[0], w.root[1], w.tau_s, w.g
        ));
    }
    for u in c.undecided.iter().take(8) {
        let mut where_ = Vec::new();
        if let Some([a, b]) = u.tau_s {
            where_.push(format!("tau [{a:.6}, {b:.6}] s"));
        }
        if let Some([a, b]) = u.omega_rad_s {
            where_.push(format!("omega [{a:.4}, {b:.4}] rad/s"));
        }
        lines.push(format!("  undecided: {} ({})", u.reason, where_.join(", ")));
    }
    if c.undecided.len() > 8 {
        lines.push(format!(
            "  ... {} more undecided entries (--json lists them)",
            c.undecided.len() - 8
        ));
    }
    lines
}
