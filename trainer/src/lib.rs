//! trainer
pub mod ops;
