//! Writing an output file whole or not at all: into a file beside it, then
//! renamed over it, so that a kill, a full disk or a failed run never
//! leaves a torn file in place of a whole one. What the user named is kept
//! for what it is: a device or a pipe (`--out /dev/null`) is written into,
//! not replaced, and a symbolic link's target is replaced, not the link.

use std::path::{Path, PathBuf};

/// Longest file name, in bytes, kept from the target in the part file's
/// name: most file systems allow 255, and the part adds a dot, a `~` where
/// the name was cut, the process id and `.part`.
const NAME_KEPT: usize = 200;

/// An output file being written in place of another.
#[derive(Debug)]
pub struct WholeFile {
    /// The file that is replaced when the write is done.
    target: PathBuf,
    /// The file written into first; none when the target is written into
    /// directly (a device, a pipe, a dangling link).
    part: Option<PathBuf>,
}

impl WholeFile {
    /// Plans the write of `path`.
    pub fn new(path: &Path) -> WholeFile {
        let link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
        let target = match link {
            true => std::fs::canonicalize(path).ok(),
            false => Some(path.to_path_buf()),
        };
        let Some(target) = target else {
            // A dangling link: writing through it creates its target.
            return WholeFile {
                target: path.to_path_buf(),
                part: None,
            };
        };
        let special = std::fs::metadata(&target).is_ok_and(|m| !m.is_file() && !m.is_dir());
        let part = (!special).then(|| part_file(&target));
        WholeFile { target, part }
    }

    /// The file to write into.
    pub fn path(&self) -> &Path {
        self.part.as_deref().unwrap_or(&self.target)
    }

    /// Whether the write could be done, found out before the work that
    /// produces it: the part file is created and removed again. A device or
    /// a pipe is not tried (opening a pipe waits for its reader).
    pub fn check(&self) -> std::io::Result<()> {
        if self.target.is_dir() {
            return Err(std::io::Error::other("it is a directory"));
        }
        if self.target.as_os_str().as_encoded_bytes().ends_with(b"/") {
            // The part file would be written beside it, and only the
            // rename would fail, after the work.
            return Err(std::io::Error::other(
                "it ends in '/', as a directory's name does",
            ));
        }
        match &self.part {
            Some(part) => std::fs::write(part, b"").and_then(|()| std::fs::remove_file(part)),
            None => Ok(()),
        }
    }

    /// Makes what was written into [`WholeFile::path`] the target: synced
    /// to disk, given the old file's permissions, renamed over it.
    pub fn commit(self) -> std::io::Result<()> {
        let Some(part) = &self.part else {
            return Ok(());
        };
        let done = std::fs::File::open(part)
            .and_then(|f| f.sync_all())
            .and_then(|()| match std::fs::metadata(&self.target) {
                Ok(old) => std::fs::set_permissions(part, old.permissions()),
                Err(_) => Ok(()),
            })
            .and_then(|()| std::fs::rename(part, &self.target));
        match done {
            Ok(()) => remove_stale_parts(&self.target),
            Err(_) => self.abandon(),
        }
        done
    }

    /// Removes the part file of a write that failed.
    pub fn abandon(&self) {
        if let Some(part) = &self.part {
            let _ = std::fs::remove_file(part);
        }
    }
}

/// The part file beside `target`: in the same directory (a rename does not
/// cross file systems), hidden, named by the process so that two writers do
/// not share it, and short enough for the file system.
fn part_file(target: &Path) -> PathBuf {
    target.with_file_name(format!(
        ".{}.{}.part",
        kept_name(target),
        std::process::id()
    ))
}

/// The target's file name as its part files carry it: whole, or cut and
/// marked with a `~`, so that a cut name's part is never taken for the
/// part of a file whose whole name is the cut.
fn kept_name(target: &Path) -> String {
    let name = target.file_name().unwrap_or_default().to_string_lossy();
    if name.len() <= NAME_KEPT {
        return name.into_owned();
    }
    let mut cut = NAME_KEPT;
    while !name.is_char_boundary(cut) {
        cut -= 1;
    }
    format!("{}~", &name[..cut])
}

/// Removes the part files of `target` that writers killed before their
/// rename left behind: those whose process is gone. A live process's part
/// (another writer at work, or a reused process id) is left alone, and so
/// is every part of a name too long to keep whole: two such names may
/// share their cut.
fn remove_stale_parts(target: &Path) {
    if target.file_name().is_some_and(|n| n.len() > NAME_KEPT) {
        return;
    }
    let Some(dir) = target.parent().map(|d| match d.as_os_str().is_empty() {
        true => Path::new("."),
        false => d,
    }) else {
        return;
    };
    let prefix = format!(".{}.", kept_name(target));
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let pid = name
            .strip_prefix(&prefix)
            .and_then(|rest| rest.strip_suffix(".part"))
            .filter(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()));
        let gone = pid.is_some_and(|pid| !Path::new("/proc").join(pid).exists());
        if gone && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("vantage-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_file_is_replaced_whole_keeping_its_permissions_and_no_part_is_left() {
        use std::os::unix::fs::PermissionsExt;
        let dir = scratch("whole");
        let out = dir.join("p.json");
        std::fs::write(&out, "old").unwrap();
        std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o600)).unwrap();
        let r = WholeFile::new(&out);
        r.check().unwrap();
        assert_ne!(r.path(), out);
        std::fs::write(r.path(), "new").unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
        r.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        let mode = std::fs::metadata(&out).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o600);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn a_killed_writers_part_is_removed_by_the_next_write_and_a_live_ones_kept() {
        let dir = scratch("stale");
        let out = dir.join("p.json");
        // Process ids stop below 2^22 on Linux: this one is never alive.
        let stale = dir.join(".p.json.999999999.part");
        let live = dir.join(format!(
            ".p.json.{}.part",
            std::os::unix::process::parent_id()
        ));
        let other = dir.join(".q.json.999999999.part");
        for f in [&stale, &live, &other] {
            std::fs::write(f, "torn").unwrap();
        }
        let r = WholeFile::new(&out);
        std::fs::write(r.path(), "new").unwrap();
        r.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        assert!(!stale.exists());
        assert!(live.exists() && other.exists());
    }

    #[test]
    fn a_link_replaces_its_target_and_a_device_is_written_into() {
        let dir = scratch("link");
        let (target, link) = (dir.join("t.json"), dir.join("l.json"));
        std::fs::write(&target, "old").unwrap();
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let r = WholeFile::new(&link);
        std::fs::write(r.path(), "new").unwrap();
        r.commit().unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        let null = WholeFile::new(Path::new("/dev/null"));
        assert_eq!(null.path(), Path::new("/dev/null"));
        null.check().unwrap();
        null.commit().unwrap();
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
        let long = dir.join("x".repeat(250));
        let r = WholeFile::new(&long);
        r.check().unwrap();
        assert!(WholeFile::new(&dir).check().is_err());
        // A name ending in '/' is a directory's: refused before the work.
        let slash = dir.join("new/");
        assert!(WholeFile::new(&slash).check().is_err());
    }

    #[test]
    fn a_cut_names_part_is_never_taken_for_a_whole_names() {
        let dir = scratch("cut");
        let (whole, longer) = ("a".repeat(NAME_KEPT), "a".repeat(NAME_KEPT + 30));
        let cut = part_file(&dir.join(&longer));
        let name = cut.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(&format!(".{whole}~.")), "{name}");
        // The longer name's part, left by a killed writer, is not removed
        // by a write of the 200-byte name, nor by one of the longer name.
        let stale = dir.join(format!(".{whole}~.999999999.part"));
        std::fs::write(&stale, "torn").unwrap();
        for target in [&whole, &longer] {
            let r = WholeFile::new(&dir.join(target));
            std::fs::write(r.path(), "new").unwrap();
            r.commit().unwrap();
        }
        assert!(stale.exists());
    }
}
