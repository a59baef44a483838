//! Figures (to come).
