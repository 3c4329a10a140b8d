//! One file per command: its arguments and the library calls that serve it.

pub mod actor;
pub mod cleanup;
pub mod common;
pub mod eval;
pub mod export;
pub mod gen_data;
pub mod launch;
pub mod merge;
pub mod objects;
pub mod render;
pub mod replay;
pub mod run;
pub mod train;
