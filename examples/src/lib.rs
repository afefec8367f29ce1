//! The programs are the `[[example]]` targets of this package: `cargo run --release --example NAME`.
