//! Figures from a run log (work in progress).
