//! The end-to-end tests, linked as one test binary (one link instead of
//! eight): real `vantage` processes, real shared memory. Helpers are in
//! `common`.

mod closed_loop;
mod common;
mod descriptors;
mod eval_cli;
mod external;
mod ipc_exchange;
mod launcher_kill;
mod learn_cli;
mod private_memory;
mod python;
mod recording;
mod replay;
mod run_folder;
mod shards;
mod supervision;
mod two_hosts;
mod world_cli;
