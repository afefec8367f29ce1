//! Integration tests of conduit-app, one test binary (each file a module: one link, not one per file).

mod boundaries;
mod cli;
mod common;
mod conduit;
mod entropic;
mod faults;
mod particles;
mod ranks;
mod scene_fuzz;
mod study;
mod validation;
