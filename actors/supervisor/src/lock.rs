//! One run per folder: a run holds an exclusive advisory lock on its
//! folder's `lock` file for as long as it runs. The kernel drops the lock
//! when the process ends, however it ends, so a killed run never leaves a
//! folder locked.

use crate::SupervisorError;
use std::io::{Read, Seek, Write};
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

/// The held lock of a run folder; released when dropped.
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
}

impl RunLock {
    /// Locks run folder `dir` (which must exist), or says which process holds it.
    pub fn take(dir: &Path) -> Result<RunLock, SupervisorError> {
        let path: PathBuf = dir.join("lock");
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(SupervisorError::file(&path))?;
        // SAFETY: flock only reads the descriptor, which `file` keeps open.
        let locked = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } == 0;
        if !locked {
            let mut holder = String::new();
            file.read_to_string(&mut holder).ok();
            return Err(SupervisorError::Locked {
                dir: dir.to_path_buf(),
                holder: holder.trim().to_string(),
            });
        }
        // Who holds it, for the message another run will print.
        let pid = std::process::id().to_string();
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(pid.as_bytes()))
            .map_err(SupervisorError::file(&path))?;
        Ok(RunLock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_folder_is_refused_until_the_first_is_dropped() {
        let dir = std::env::temp_dir().join(format!("vantage-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let first = RunLock::take(&dir).unwrap();
        // flock locks belong to the open file, so a second open in the same
        // process conflicts just as another process would.
        let e = RunLock::take(&dir).unwrap_err().to_string();
        assert!(
            e.contains("in use by another run") && e.contains(&std::process::id().to_string()),
            "{e}"
        );
        drop(first);
        assert!(RunLock::take(&dir).is_ok());
        std::fs::remove_dir_all(&dir).ok();
    }
}
