//! # lbm-entropic
//!
//! Entropic lattice Boltzmann (ELBM) for lbm-rs. This crate will hold the H-function
//! H(f) = sum_i f_i ln(f_i / w_i), the over-relaxation solve H(f + alpha (f^eq - f)) = H(f) for the
//! non-trivial root alpha in (1, alpha_max] by bracketed bisection and Newton-Raphson, and an
//! entropic collision operator that plugs into [`lbm_core::Collision`] like BGK, solving only at
//! nodes far from equilibrium (alpha = 2, i.e. BGK, elsewhere). Until then it re-exports nothing
//! beyond the core lattice it will build on:
//!
//! ```
//! use lbm_core::{D2Q9, Lattice};
//! // The entropic operator will relax with beta = 1/(2 tau) on this lattice.
//! assert_eq!(D2Q9::Q, 9);
//! ```
