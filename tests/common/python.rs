//! The Python the Python tests run: `$VANTAGE_PYTHON` as given, else a
//! virtual environment under the target folder, made with `python3 -m venv`
//! and filled from python/requirements.txt the first time (and whenever the
//! requirements change). Nothing is skipped: when Python cannot be set up,
//! every Python test fails and says why.

use super::bounded::output_within;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

/// The repository's `python/` folder.
pub fn package_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("python")
}

/// The interpreter, set up once per test binary.
pub fn interpreter() -> PathBuf {
    static PYTHON: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    match PYTHON.get_or_init(set_up) {
        Ok(p) => p.clone(),
        Err(why) => panic!("Python cannot be set up for the Python tests: {why}"),
    }
}

fn set_up() -> Result<PathBuf, String> {
    if let Some(given) = std::env::var_os("VANTAGE_PYTHON").filter(|p| !p.is_empty()) {
        let python = PathBuf::from(given);
        return check_imports(&python).map(|()| python);
    }
    // target/debug/vantage -> target/python-venv
    let target = Path::new(super::EXE)
        .parent()
        .and_then(Path::parent)
        .ok_or("no target folder")?;
    let venv = target.join("python-venv");
    let python = venv.join("bin/python");
    let requirements = package_dir().join("requirements.txt");
    let wanted = std::fs::read_to_string(&requirements)
        .map_err(|e| format!("{}: {e}", requirements.display()))?;
    let stamp = venv.join("vantage-requirements.txt");
    if python.is_file() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(&wanted) {
        return check_imports(&python).map(|()| python);
    }
    let base = std::env::var("VANTAGE_PYTHON_BASE").unwrap_or_else(|_| "python3".into());
    // A missing interpreter is named here rather than in a spawn panic.
    Command::new(&base)
        .arg("--version")
        .output()
        .map_err(|e| format!("cannot run `{base}`: {e}; install Python 3 (with venv and pip), or set VANTAGE_PYTHON to an interpreter that has python/requirements.txt"))?;
    step(
        Command::new(&base)
            .args(["-m", "venv", "--clear"])
            .arg(&venv),
        &format!("`{base} -m venv {}`", venv.display()),
    )?;
    step(
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
                "-r",
            ])
            .arg(&requirements),
        &format!("pip install -r {}", requirements.display()),
    )?;
    std::fs::write(&stamp, &wanted).map_err(|e| format!("{}: {e}", stamp.display()))?;
    check_imports(&python).map(|()| python)
}

fn step(cmd: &mut Command, what: &str) -> Result<(), String> {
    let out = output_within(cmd, Duration::from_secs(600));
    if out.status.success() {
        return Ok(());
    }
    Err(format!(
        "{what} failed ({}): {}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    ))
}

fn check_imports(python: &Path) -> Result<(), String> {
    Command::new(python)
        .arg("--version")
        .output()
        .map_err(|e| format!("cannot run {} (VANTAGE_PYTHON?): {e}", python.display()))?;
    step(
        Command::new(python).args(["-c", "import iceoryx2, numpy"]),
        &format!("{} importing iceoryx2 and numpy", python.display()),
    )
}
