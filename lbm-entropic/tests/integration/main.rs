//! Integration tests of lbm-entropic, one test binary (each file a module: one link, not one per file).

mod kernel;
mod properties;
