//! SIGKILL of the launcher: no child survives it, and the next start removes
//! what the killed run left in shared memory.

use crate::common;

use common::{alive, children_of, probe_descriptor, temp_dir, write, Launch};
use std::time::{Duration, Instant};

#[test]
fn sigkill_of_the_launcher_leaves_no_child_and_no_stale_service() {
    let dir = temp_dir("lk");
    let desc = write(
        &dir,
        "probe.toml",
        &probe_descriptor("always", 10_000, 20.0),
    );
    let old_run = common::run_id("old");
    let mut launch = Launch::start(&desc, &old_run);
    assert!(launch
        .wait_for("actors ready", Duration::from_secs(30))
        .is_some());
    std::thread::sleep(Duration::from_millis(300));
    let children = children_of(launch.pid());
    assert_eq!(children.len(), 2, "{children:?}");
    let prefix = format!("vantage/{old_run}/");
    let before = vantage_runtime::iox::list_services().unwrap();
    assert!(
        before.iter().any(|s| s.starts_with(&prefix)),
        "the run has services: {before:?}"
    );

    launch.child.kill().unwrap(); // SIGKILL
    launch.child.wait().unwrap();
    let deadline = Instant::now() + Duration::from_secs(2);
    while children.iter().any(|&c| alive(c)) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    for &c in &children {
        assert!(!alive(c), "child {c} outlived its SIGKILLed launcher");
    }

    // The killed processes left their services behind; the next launcher cleans them.
    let stale = vantage_runtime::iox::list_services().unwrap();
    assert!(
        stale.iter().any(|s| s.starts_with(&prefix)),
        "SIGKILLed processes cannot clean up after themselves: {stale:?}"
    );
    let new_run = common::run_id("new");
    let mut next = Launch::start(&desc, &new_run);
    assert!(next
        .wait_for("actors ready", Duration::from_secs(30))
        .is_some());
    let after = vantage_runtime::iox::list_services().unwrap();
    assert!(
        !after.iter().any(|s| s.starts_with(&prefix)),
        "stale services of the killed run remain: {after:?}"
    );
    assert!(after
        .iter()
        .any(|s| s.starts_with(&format!("vantage/{new_run}/"))));
    drop(next);
    std::fs::remove_dir_all(dir).ok();
}
