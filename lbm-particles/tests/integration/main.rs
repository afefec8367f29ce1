//! Integration tests of lbm-particles, one test binary (each file a module: one link, not one per file).

mod contacts;
mod coupling;
mod explicit;
mod immersed;
