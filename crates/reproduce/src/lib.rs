//! # tautline-reproduce
//!
//! The paper reproduction behind `cargo xtask reproduce`:
//!
//! * [`entries`]: the data model of a run (what `summary.json` holds and `report.md` is rendered
//!   from), every entry type and shared constant; a leaf that imports no other module here.
//! * [`reproduce`]: the pipeline (Section 2's statics, the tuning runs of Table 2 and Figures
//!   5-9, the analyses of each winner), calling the sections below.
//! * [`unknown_delay`]: the section "Under the unknown delay" (`docs/math.md` ch. 10).
//! * [`planar_study`]: the section "Beyond the reduced model" (`docs/math.md` ch. 11).
//! * [`baseline`]: the rule-tuned PID the unknown-delay study compares the winners with.
//! * [`report`]: `report.md` from an [`entries::Summary`] alone.
//!
//! Invariants: the modules form no import circle (`entries` <- sections <- `reproduce`; `report`
//! reads only `entries`); the jobs they run are `tautline-tune`'s, the physics and the
//! integrators the lower crates'.

pub mod baseline;
pub mod entries;
pub mod planar_study;
pub mod report;
pub mod reproduce;
pub mod unknown_delay;
