//! Subcommands, one module each, plus the error type that maps failures to exit codes.

pub mod compare;
pub mod output;
pub mod robustness;
pub mod simulate;
pub mod stability;
pub mod statics;
pub mod sweep;
pub mod transmission;
pub mod tune;

use std::process::ExitCode;

/// Why a subcommand failed; decides the exit code.
#[derive(Debug)]
pub enum CmdError {
    /// The user's input (a file, an option) is invalid: exit code 2.
    BadInput(anyhow::Error),
    /// Something else went wrong (e.g. an output file could not be written): exit code 1.
    Failed(anyhow::Error),
}

/// A library job's failure that is not the user's input (checked before the job runs), except
/// a run the memory budget refuses before it starts (too many threads or samples for the
/// horizon): bad input, exit 2.
impl From<tautline_tune::TuneError> for CmdError {
    fn from(e: tautline_tune::TuneError) -> Self {
        match e {
            tautline_tune::TuneError::MemoryBudget { .. } => CmdError::BadInput(e.into()),
            e => CmdError::Failed(e.into()),
        }
    }
}

/// The one loop a subcommand studies: `--controller` with its `--params`.
#[derive(Debug, clap::Args)]
pub struct ControllerArgs {
    /// Controller: rtdc or rc.
    #[arg(long, value_name = "rtdc|rc")]
    pub controller: String,
    /// Gains, comma separated: rtdc alpha,beta,gamma,k; rc kp,ki,kd,k1,k2.
    #[arg(long, value_name = "A,B,C,...", allow_hyphen_values = true)]
    pub params: String,
}

impl ControllerArgs {
    /// The controller and its gains (one parser for every subcommand and the tuner); bad input
    /// names the value.
    pub fn parse(
        &self,
    ) -> Result<
        (
            tautline_control::ControllerKind,
            tautline_control::ControllerSpec,
        ),
        CmdError,
    > {
        let kind = tautline_control::ControllerKind::parse(&self.controller).map_err(bad)?;
        let spec = kind.parse_params(&self.params).map_err(bad)?;
        Ok((kind, spec))
    }
}

/// The user's input is invalid: exit code 2.
pub(crate) fn bad(e: impl Into<anyhow::Error>) -> CmdError {
    CmdError::BadInput(e.into())
}

/// Something other than the input went wrong: exit code 1.
pub(crate) fn failed(e: impl Into<anyhow::Error>) -> CmdError {
    CmdError::Failed(e.into())
}

/// Result of a subcommand.
pub type CmdResult = Result<(), CmdError>;

/// The most threads `--threads` may ask for.
pub const MAX_THREADS: usize = 1024;

/// The rayon pool of `--threads` (default: every core): 0 or more than [`MAX_THREADS`] is bad
/// input naming the value; a request beyond [`tautline_tune::pool::oversubscription_cap`] runs
/// at the cap, said on stderr. Results never depend on the count.
pub fn worker_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, CmdError> {
    let n = match threads {
        Some(0) => {
            return Err(CmdError::BadInput(anyhow::anyhow!(
                "--threads 0: at least 1"
            )));
        }
        Some(n) if n > MAX_THREADS => {
            return Err(CmdError::BadInput(anyhow::anyhow!(
                "--threads {n}: at most {MAX_THREADS}"
            )));
        }
        Some(n) => n,
        None => tautline_tune::pool::cores(),
    };
    let cores = tautline_tune::pool::cores();
    if let Some(note) = tautline_tune::pool::capped_note(n, cores) {
        eprintln!("tautline: {note}");
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(tautline_tune::pool::pool_threads(n, cores))
        .build()
        .map_err(|e| CmdError::Failed(anyhow::anyhow!(e).context("starting the worker threads")))
}

/// Flushes stdout: an error (a closed pipe, a full disk) is a failure, exit code 1.
pub fn flush_stdout() -> CmdResult {
    use std::io::Write as _;
    std::io::stdout()
        .flush()
        .map_err(|e| CmdError::Failed(anyhow::anyhow!(e).context("writing to stdout")))
}

/// Prints the error (with its causes) to stderr and returns the exit code.
pub fn finish(result: CmdResult) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CmdError::BadInput(e)) => {
            eprintln!("error: {}", message(&e));
            ExitCode::from(2)
        }
        Err(CmdError::Failed(e)) => {
            eprintln!("error: {}", message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", leaving out a cause whose text the message already
/// ends with (the library errors that name their cause in their own text, "cannot write F:
/// CAUSE", also return it as their source).
fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.ends_with(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::message;

    #[test]
    fn a_cause_already_in_the_message_is_not_repeated() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = anyhow::Error::new(tautline_model::figures::FigureError::Io {
            path: "/x/fig.svg".into(),
            source: io,
        });
        assert_eq!(message(&e), "cannot write /x/fig.svg: no such file");
        let e = anyhow::anyhow!("inner").context("outer");
        assert_eq!(message(&e), "outer: inner");
    }
}
