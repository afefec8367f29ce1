//! Integration tests of lbm-core, one test binary (each file a module: one link, not one per file).

mod common;
mod in_place;
mod invariants;
mod kernels;
mod storage;
