//! Shared memory private to the user who runs vantage.
//!
//! iceoryx2 keeps its node and service records under a root folder (by
//! default one fixed folder in the system's temporary directory, shared by
//! every user) and its segments under /dev/shm, where the management
//! segment is world-writable. vantage instead uses a per-user root
//! (`$VANTAGE_IOX_ROOT`, else `$XDG_RUNTIME_DIR/vantage-iceoryx2`, else
//! `/tmp/vantage-u<uid>`), created 0700 and refused when another user owns
//! it or others may enter it, and a per-user file prefix (`vantage_u<uid>_`);
//! its management segment is made 0600 once it exists, is checked for its
//! owner before use, and a damaged one is removed and recreated rather than
//! waited on.

use crate::iox::IoxError;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The size iceoryx2 0.10 gives its management segment: a storage header
/// and one counter. Any other size is a damaged (truncated) segment.
pub const MANAGEMENT_SEGMENT_BYTES: u64 = 16;

fn uid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The prefix of every file this user's vantage creates under /dev/shm and
/// the root folder (`$VANTAGE_IOX_PREFIX` sets another one, for a separate
/// instance; it must be a file-name fragment).
pub fn prefix() -> String {
    match std::env::var("VANTAGE_IOX_PREFIX") {
        Ok(p) if !p.is_empty() => p,
        _ => format!("vantage_u{}_", uid()),
    }
}

/// This user's iceoryx2 root folder.
pub fn root() -> PathBuf {
    if let Some(dir) = std::env::var_os("VANTAGE_IOX_ROOT") {
        return PathBuf::from(dir);
    }
    match std::env::var_os("XDG_RUNTIME_DIR") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir).join("vantage-iceoryx2"),
        _ => PathBuf::from(format!("/tmp/vantage-u{}", uid())),
    }
}

/// Makes this process, and every process it starts, use the iceoryx2
/// domain `name` beside this user's own: its files are prefixed
/// `<prefix><name>_` and kept under `<root>/<name>`. Two hosts of one
/// multi-host dataflow run on one machine so, each in a domain of its own,
/// joined only by their bridges. Call it before any thread starts and
/// before any shared memory is opened: it sets `VANTAGE_IOX_PREFIX` and
/// `VANTAGE_IOX_ROOT` for this process.
pub fn enter_domain(name: &str) -> Result<(), String> {
    if name.is_empty()
        || name.len() > 16
        || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-')
    {
        return Err(format!(
            "domain `{name}`: use 1 to 16 letters, digits and `-`"
        ));
    }
    let prefix = format!("{}{name}_", prefix());
    let root = root().join(name);
    // SAFETY (std's contract for set_var): the caller runs this before any
    // other thread exists, so nothing reads the environment meanwhile.
    std::env::set_var("VANTAGE_IOX_PREFIX", prefix);
    std::env::set_var("VANTAGE_IOX_ROOT", root);
    Ok(())
}

fn refused(what: String) -> IoxError {
    IoxError::new("keeping shared memory private", std::io::Error::other(what))
}

/// Creates and checks the root folder and the management segment, once per
/// process; every later call returns the first answer.
pub fn ensure() -> Result<(), IoxError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    let done = DONE.get_or_init(|| check_root(&root()).and_then(|()| guard_management()));
    done.clone().map_err(refused)
}

/// The root exists, is a real folder of this user, and others cannot enter it.
fn check_root(dir: &Path) -> Result<(), String> {
    if let Err(e) = std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
    {
        return Err(format!("{}: cannot create it: {e}", dir.display()));
    }
    let meta = std::fs::symlink_metadata(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    if !meta.is_dir() {
        return Err(format!(
            "{} is not a folder (a link?); vantage will not put shared memory there",
            dir.display()
        ));
    }
    if meta.uid() != uid() {
        return Err(format!(
            "{} belongs to uid {}, not to you (uid {}): another user could read or remove your shared memory; remove it, or set VANTAGE_IOX_ROOT to a folder of yours",
            dir.display(),
            meta.uid(),
            uid()
        ));
    }
    if meta.mode() & 0o077 != 0 {
        return Err(format!(
            "{} has mode {:o}, open to other users: run `chmod 700 {}` or set VANTAGE_IOX_ROOT",
            dir.display(),
            meta.mode() & 0o777,
            dir.display()
        ));
    }
    Ok(())
}

/// This user's management segments under /dev/shm.
pub fn management_segments() -> Vec<PathBuf> {
    let prefix = prefix();
    let Ok(dir) = std::fs::read_dir("/dev/shm") else {
        return Vec::new();
    };
    dir.flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            name.starts_with(&prefix) && name.ends_with(".global_mgmt")
        })
        .collect()
}

/// Refuses a management segment another user made; removes a truncated one
/// (iceoryx2 would wait on it for ever); makes it private.
fn guard_management() -> Result<(), String> {
    for path in management_segments() {
        let meta =
            std::fs::symlink_metadata(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        if meta.uid() != uid() {
            return Err(format!(
                "{} belongs to uid {}, not to you: it was planted; remove it as root",
                path.display(),
                meta.uid()
            ));
        }
        if meta.len() != MANAGEMENT_SEGMENT_BYTES {
            eprintln!(
                "{}: {} bytes, not {MANAGEMENT_SEGMENT_BYTES}: a damaged management segment; removing it",
                path.display(),
                meta.len()
            );
            std::fs::remove_file(&path)
                .map_err(|e| format!("{}: cannot remove it: {e}", path.display()))?;
        }
    }
    Ok(())
}

/// Makes this user's management segments 0600 (iceoryx2 creates them for
/// every user).
pub fn seal_management() {
    for path in management_segments() {
        let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600));
    }
}

/// Removes this user's management segments (iceoryx2 recreates them); for
/// a segment whose contents are garbage. Returns what was removed.
pub fn remove_management() -> Vec<PathBuf> {
    management_segments()
        .into_iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .collect()
}
