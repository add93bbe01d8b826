//! A fuzzing harness for strokerd's parsers that runs on the stable toolchain.
//!
//! Each target ([`targets`]) is a `fn(&[u8]) -> Outcome` calling a real parser: errors are
//! expected, panics are crashes. [`engine`] feeds it seeded, deterministic mutations
//! ([`mutate`]) of real inputs ([`seeds`]), catches panics, and keeps every input whose
//! [`outcome::Outcome`] (the parser's result class: success shape or error kind) was not seen
//! before, so it steers towards new error paths. That is an outcome signal, not code coverage:
//! see docs/fuzzing.md for what the numbers mean. Aborts (a failed huge allocation) cannot be
//! caught in-process: [`abort_guard`] writes the input that caused one to disk first.

pub mod abort_guard;
pub mod bag_fields;
pub mod engine;
pub mod mutate;
pub mod outcome;
pub mod seeds;
pub mod targets;
