//! Output files: every file the project writes goes through here.
//!
//! - **Checked before the work.** [`check_files`] and [`check_dir`] run before a
//!   render or a bench starts, so a target that cannot be written fails at once,
//!   not after the work is done.
//! - **Written atomically.** [`write_atomic`] writes a temporary file in the target's
//!   folder, flushes it to disk and renames it over the target: a crash or a full
//!   disk never leaves half a file, and a failed run leaves an existing output as
//!   it was.
//! - **Only regular files are replaced.** A target that exists and is anything else
//!   (a folder, a device such as `/dev/full`, a pipe, a socket) is refused: the
//!   rename would replace the node itself.
//! - **Symbolic links are written through.** The file a link points to is replaced
//!   and the link stays (a link to something that is not a regular file is refused
//!   like that thing; a dangling link makes its target).
//! - **Two outputs of one run never name the same file** (after links and `..` are
//!   resolved): the second would replace the first.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Links followed at most (as the kernel's ELOOP limit).
const MAX_LINKS: usize = 40;

/// What kind of thing a path names, for messages.
fn kind(ft: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_file() {
        "a file"
    } else if ft.is_dir() {
        "a folder"
    } else if ft.is_char_device() || ft.is_block_device() {
        "a device"
    } else if ft.is_fifo() {
        "a pipe"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// The path a write to `path` replaces: `path` itself, or the end of the chain of
/// links it starts. Errors if that exists and is not a regular file.
pub fn resolve(path: &Path) -> Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&p) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(p),
            Err(e) => return Err(Error::io(path, "cannot inspect", e)),
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&p).map_err(|e| Error::io(path, "cannot read the link", e))?;
                p = match p.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            Ok(m) if m.is_file() => return Ok(p),
            Ok(m) => {
                let via = if p == path { String::new() } else { format!("the link's target {}: ", p.display()) };
                let msg = format!("{via}exists and is {}; refusing to replace it with a file", kind(m.file_type()));
                return Err(Error::file(path, msg));
            }
        }
    }
    Err(Error::file(path, format!("more than {MAX_LINKS} symbolic links in a chain")))
}

/// The folder a file at `path` lives in.
fn folder(path: &Path) -> &Path {
    path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// The temporary file a write to `target` goes through.
fn temporary(target: &Path) -> Result<PathBuf> {
    let name = target.file_name().ok_or_else(|| Error::file(target, "not a file path"))?;
    Ok(folder(target).join(format!(".{}.tmp{}", name.to_string_lossy(), std::process::id())))
}

/// Checks that `path` can be written: what it replaces is a regular file or
/// nothing, its folder exists, and a file can be made there (a probe file is
/// created and removed). Returns the path a write will replace.
pub fn check_file(path: &Path) -> Result<PathBuf> {
    let target = resolve(path)?;
    let dir = folder(&target);
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(Error::file(path, format!("{} is not a folder", dir.display()))),
        Err(_) => return Err(Error::file(path, format!("the folder {} does not exist", dir.display()))),
    }
    let probe = temporary(&target)?;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|e| Error::io(path, "cannot write in its folder", e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(target)
}

/// A file's identity for [`check_files`]: its folder resolved (links, `..`) and its
/// name.
fn identity(target: &Path) -> PathBuf {
    let dir = std::fs::canonicalize(folder(target)).unwrap_or_else(|_| folder(target).to_path_buf());
    dir.join(target.file_name().unwrap_or_default())
}

/// [`check_file`] for every output of one run, and that no two of them name the
/// same file. `outputs` pairs each path with the option that gave it (for
/// messages).
pub fn check_files(outputs: &[(&str, &Path)]) -> Result<()> {
    let mut seen: Vec<(&str, &Path, PathBuf)> = Vec::new();
    for &(what, path) in outputs {
        let id = identity(&check_file(path).map_err(|e| e.within(what))?);
        if let Some((other, other_path, _)) = seen.iter().find(|s| s.2 == id) {
            let msg = format!(
                "{} and {other} {} name the same file: the second would replace the first",
                path.display(),
                other_path.display()
            );
            return Err(Error::flag(what, msg));
        }
        seen.push((what, path, id));
    }
    Ok(())
}

/// Checks that files can be written into the folder `dir`, creating it (and its
/// parents) if needed.
pub fn check_dir(dir: &Path) -> Result<()> {
    if let Ok(m) = std::fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(Error::file(dir, format!("exists and is {}, not a folder", kind(m.file_type()))));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, "cannot create the folder", e))?;
    check_file(&dir.join(".icpreview-probe")).map(|_| ())
}

/// Checks that a folder files may go into later (the window's snapshots) will take
/// them, without making it now: if it exists it must be a folder that takes a file;
/// if not, its nearest existing ancestor must be a folder.
pub fn check_dir_later(dir: &Path) -> Result<()> {
    if std::fs::metadata(dir).is_ok() {
        return check_dir(dir);
    }
    let mut up = dir.parent();
    while let Some(p) = up.filter(|p| !p.as_os_str().is_empty()) {
        match std::fs::metadata(p) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(m) => {
                return Err(Error::file(dir, format!("{} is {}, not a folder", p.display(), kind(m.file_type()))));
            }
            Err(_) => up = p.parent(),
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (see the module doc): through links, never
/// over anything but a regular file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let target = resolve(path)?;
    let tmp = temporary(&target)?;
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, &target)?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| Error::io(path, "cannot write", e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("icpreview-output-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn writes_replace_regular_files_and_refuse_everything_else() {
        let d = dir("kinds");
        let f = d.join("a.json");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        // A folder and a device are refused, before and at the write, untouched.
        let sub = d.join("sub");
        std::fs::create_dir(&sub).unwrap();
        for p in [sub.as_path(), Path::new("/dev/null")] {
            let e = format!("{:#}", write_atomic(p, b"x").unwrap_err());
            assert!(e.contains("refusing"), "{e}");
            assert!(check_file(p).is_err());
        }
        assert!(sub.is_dir());
        {
            use std::os::unix::fs::FileTypeExt;
            assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
        }
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left.len(), 2, "{left:?}");
    }

    #[test]
    fn links_are_written_through_and_stay_links() {
        let d = dir("links");
        let real = d.join("real.exr");
        std::fs::write(&real, b"old").unwrap();
        let link = d.join("link.exr");
        std::os::unix::fs::symlink("real.exr", &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        // A dangling link makes its target; a link to a folder is refused.
        let dangling = d.join("dangling.exr");
        std::os::unix::fs::symlink("made.exr", &dangling).unwrap();
        write_atomic(&dangling, b"made").unwrap();
        assert_eq!(std::fs::read(d.join("made.exr")).unwrap(), b"made");
        let to_dir = d.join("to-dir");
        std::os::unix::fs::symlink(&d, &to_dir).unwrap();
        assert!(write_atomic(&to_dir, b"x").is_err());
        assert!(std::fs::symlink_metadata(&to_dir).unwrap().file_type().is_symlink());
    }

    #[test]
    fn two_outputs_naming_one_file_are_refused() {
        let d = dir("same");
        let a = d.join("x.exr");
        let b = d.join("sub/../x.exr");
        std::fs::create_dir(d.join("sub")).unwrap();
        let link = d.join("l.exr");
        std::os::unix::fs::symlink("x.exr", &link).unwrap();
        assert!(check_files(&[("-o", &a), ("--stats", &d.join("s.json"))]).is_ok());
        for other in [&a, &b, &link] {
            let e = format!("{:#}", check_files(&[("-o", &a), ("--stats", other)]).unwrap_err());
            assert!(e.contains("name the same file"), "{e}");
        }
        let e = format!("{:#}", check_files(&[("-o", &d.join("nowhere/x.exr"))]).unwrap_err());
        assert!(e.contains("does not exist"), "{e}");
        std::fs::write(&a, b"image").unwrap();
        let e = format!("{:#}", check_dir(&a).unwrap_err());
        assert!(e.contains("is a file, not a folder"), "{e}");
        assert!(check_dir(&d.join("new/deeper")).is_ok() && d.join("new/deeper").is_dir());
        // Later: nothing is made now, and a file in the way is found.
        assert!(check_dir_later(&d.join("later/snaps")).is_ok() && !d.join("later").exists());
        let e = format!("{:#}", check_dir_later(&a.join("snaps")).unwrap_err());
        assert!(e.contains("is a file, not a folder"), "{e}");
    }
}
