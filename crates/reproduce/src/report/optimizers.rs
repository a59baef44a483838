//! Is HHO the right tool: every optimiser at the HHO run's evaluation budget.

use std::fmt::{self, Write as _};

use super::{Ctx, fit, in_run_order};

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(o, "## Is HHO the right tool? (same evaluation budget)\n")?;
    writeln!(
        o,
        "`hho` is the optimiser as published (every move evaluated, the Levy-flight scale 0.01 as \
         printed); `hho-code` runs it as the authors' MATLAB code does: Levy scale 1.0, the \
         population evaluated at the top of each of the T iterations (so the T-th move is never \
         scored: N T hawk evaluations plus the dives) and no reuse of dive costs (docs/math.md \
         ch. 5); `de` and `pso` run with their defaults. How to \
         read a best fitness (constants in the table of Section 4): from `J_max - K_error T_end` up \
         to `J_max` it is a failed run, whose error left the bound `e_bound` at \
         `t = (J_max - cost) / K_error`; above `J_max + 1` the best candidate breaks the stability \
         constraint; below, it is the paper's fitness of a run that stayed within the bound.\n"
    )?;
    writeln!(
        o,
        "| scenario.controller | optimiser | best fitness | evaluations | wall s |\n|---|---|---|---|---|"
    )?;
    for (key, list) in in_run_order(s, &s.optimizers) {
        for e in list {
            writeln!(
                o,
                "| {key} | {} | {} | {} | {:.1} |",
                e.optimizer,
                fit(e.best_cost),
                e.evaluations,
                e.wall_s
            )?;
        }
    }
    writeln!(o)
}
