//! Typed errors. Every variant names the offending field and its value.

use thiserror::Error;

/// Errors returned by parameter validation, bound construction and runs.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// The population is too small for the algorithm.
    #[error("population = {value} must be >= {min}")]
    Population {
        /// The value given.
        value: usize,
        /// The smallest allowed value.
        min: usize,
    },
    /// The number of iterations is zero.
    #[error("iterations = {0} must be >= 1")]
    Iterations(usize),
    /// No seed was given; every run must be reproducible.
    #[error("seed = None: a seed must be given (runs are reproducible by design)")]
    MissingSeed,
    /// The bounds have no dimensions.
    #[error("bounds: dimension = 0 must be >= 1")]
    EmptyBounds,
    /// Lower and upper bound vectors differ in length.
    #[error("bounds: lower has {lower} entries but upper has {upper}")]
    BoundsLength {
        /// Length of the lower bound vector.
        lower: usize,
        /// Length of the upper bound vector.
        upper: usize,
    },
    /// A bound is NaN or infinite.
    #[error("bounds: {which}[{index}] = {value} must be finite")]
    NonFiniteBound {
        /// `"lower"` or `"upper"`.
        which: &'static str,
        /// Dimension index.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A lower bound is not strictly below its upper bound.
    #[error("bounds: lower[{index}] = {lower} must be < upper[{index}] = {upper}")]
    UnorderedBound {
        /// Dimension index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The width `upper - lower` of a dimension overflows to infinity.
    #[error("bounds: upper[{index}] - lower[{index}] = {width} must be finite")]
    BoundsWidth {
        /// Dimension index.
        index: usize,
        /// The computed width.
        width: f64,
    },
    /// The objective's `dim()` disagrees with its bounds.
    #[error("objective: dim() = {dim} but bounds have dimension {bounds_dim}")]
    DimensionMismatch {
        /// Value of `Objective::dim`.
        dim: usize,
        /// Dimension of `Objective::bounds`.
        bounds_dim: usize,
    },
    /// A real-valued parameter is outside its allowed range.
    #[error("{name} = {value} must be {expected}")]
    Parameter {
        /// Field name, e.g. `"differential_weight"`.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Human-readable allowed range, e.g. `"in (0, 2]"`.
        expected: &'static str,
    },
    /// `next_iter` was called before `init`.
    #[error("solver state: next_iter called before init")]
    NotInitialised,
    /// The executor's evaluation budget is zero.
    #[error("max_evals = {0} must be >= 1")]
    EvalBudget(u64),
}
