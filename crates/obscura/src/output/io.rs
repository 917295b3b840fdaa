//! Writing files safely: each output atomically (a temporary file in the target's folder,
//! flushed, fsynced and renamed over the target), and a run's outputs all or nothing
//! ([`Transaction`]).
//!
//! This is the leaf of the output layer: the mesh writers, the texture and the renderer's PNGs
//! all write through it.

use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

/// Writes `path` atomically: `write` fills a buffered temporary file in the same folder, which
/// is fsynced and renamed over `path` only if everything succeeded.
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    let dir = folder_of(path);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(io::ErrorKind::InvalidInput, "output path has no file name")
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let file = File::create(&tmp)?;
        let mut w = BufWriter::new(file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Why an output could not be planned or written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An output path names the input.
    #[error("{}: refusing to overwrite the input", .0.display())]
    IsInput(PathBuf),
    /// One path given for two outputs.
    #[error("{}: given for two outputs", .0.display())]
    Twice(PathBuf),
    /// An output path names a folder (or ends with a path separator).
    #[error("{}: is a folder; give a file name inside it (e.g. {})", .0.display(), .0.join("out.ply").display())]
    IsFolder(PathBuf),
    /// The folder an output would be written into does not exist.
    #[error("{}: the folder {} does not exist (create it first)", path.display(), folder.display())]
    NoFolder { path: PathBuf, folder: PathBuf },
    /// The folder an output would be written into cannot be written to.
    #[error("{}: cannot write into the folder {}: {source}", path.display(), folder.display())]
    FolderNotWritable {
        path: PathBuf,
        folder: PathBuf,
        source: io::Error,
    },
    /// Writing failed.
    #[error("{}: cannot write: {source}", path.display())]
    Write { path: PathBuf, source: io::Error },
}

impl OutputError {
    /// Whether the error is the caller's (bad paths: exit code 2) rather than the system's.
    pub fn is_usage(&self) -> bool {
        !matches!(
            self,
            OutputError::Write { .. } | OutputError::FolderNotWritable { .. }
        )
    }
}

/// A run's outputs, all or nothing: each is written atomically, and if one fails (or the
/// transaction is dropped before [`Transaction::commit`]) the ones already written are
/// removed, so a failed run leaves no partial set of files behind.
#[derive(Debug, Default)]
pub struct Transaction {
    written: Vec<PathBuf>,
    committed: bool,
}

impl Transaction {
    /// Starts a transaction for `outputs` of a run that reads `input`, after checking that no
    /// output is the input, that no path is given twice and that each can be written
    /// ([`check_destination`]): all before the run does its work, so that a long bake does not
    /// fail at its end for a mistyped folder.
    pub fn begin(input: &Path, outputs: &[&Path]) -> Result<Transaction, OutputError> {
        for p in outputs {
            check_destination(p)?;
        }
        for (i, p) in outputs.iter().enumerate() {
            if same_file(p, input) {
                return Err(OutputError::IsInput(p.to_path_buf()));
            }
            if outputs[i + 1..].iter().any(|q| same_file(p, q)) {
                return Err(OutputError::Twice(p.to_path_buf()));
            }
        }
        Ok(Transaction::default())
    }

    /// Writes `path` atomically with `write`; on failure removes everything this transaction
    /// wrote and returns the error.
    pub fn write<F>(&mut self, path: &Path, write: F) -> Result<(), OutputError>
    where
        F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
    {
        self.record(path, write_atomic(path, write))
    }

    /// Writes `bytes` to `path` (see [`Transaction::write`]).
    pub fn write_bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
        self.write(path, |w| io::Write::write_all(w, bytes))
    }

    /// Records the outcome of writing `path` some other way (e.g. a writer that is atomic on
    /// its own); on failure removes everything this transaction wrote.
    pub fn record(&mut self, path: &Path, outcome: io::Result<()>) -> Result<(), OutputError> {
        match outcome {
            Ok(()) => {
                self.written.push(path.to_path_buf());
                Ok(())
            }
            Err(source) => {
                self.rollback();
                Err(OutputError::Write {
                    path: path.to_path_buf(),
                    source,
                })
            }
        }
    }

    /// The paths written so far, in order.
    pub fn written(&self) -> &[PathBuf] {
        &self.written
    }

    /// Keeps every file written; returns their paths.
    pub fn commit(mut self) -> Vec<PathBuf> {
        self.committed = true;
        std::mem::take(&mut self.written)
    }

    fn rollback(&mut self) {
        for p in self.written.drain(..) {
            let _ = std::fs::remove_file(p);
        }
    }
}

impl Drop for Transaction {
    fn drop(&mut self) {
        if !self.committed {
            self.rollback();
        }
    }
}

/// The folder `path` would be written into (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Checks, before any work, that `path` can be written as an output: it is not a folder (nor
/// ends with a separator), its folder exists and a file can be created there (a probe file is
/// created and removed at once).
pub fn check_destination(path: &Path) -> Result<(), OutputError> {
    let text = path.as_os_str().to_string_lossy();
    if path.is_dir() || text.ends_with('/') || text.ends_with(std::path::MAIN_SEPARATOR) {
        return Err(OutputError::IsFolder(path.to_path_buf()));
    }
    let folder = folder_of(path);
    if !folder.is_dir() {
        return Err(OutputError::NoFolder {
            path: path.to_path_buf(),
            folder,
        });
    }
    let probe = folder.join(format!(".obscura-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(file) => {
            drop(file);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        // Left over from a run with the same process id: the folder is writable.
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(()),
        Err(source) => Err(OutputError::FolderNotWritable {
            path: path.to_path_buf(),
            folder,
            source,
        }),
    }
}

/// True if both paths name the same existing file (or are textually the same path).
pub(crate) fn same_file(a: &Path, b: &Path) -> bool {
    if a == b {
        return true;
    }
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_removes_what_the_transaction_wrote() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.f32"), dir.path().join("no/such/b.f32"));
        let input = dir.path().join("in.obj");
        // `begin` would refuse `b` (its folder is missing); a transaction begun on `a` alone
        // still rolls `a` back when a later write fails.
        assert!(matches!(
            Transaction::begin(&input, &[&a, &b]),
            Err(OutputError::NoFolder { .. })
        ));
        let mut t = Transaction::begin(&input, &[&a]).unwrap();
        t.write_bytes(&a, b"1234").unwrap();
        assert!(a.exists());
        let e = t.write_bytes(&b, b"5678").unwrap_err();
        assert!(
            !e.is_usage() && e.to_string().contains("cannot write"),
            "{e}"
        );
        assert!(!a.exists(), "the first output was not rolled back");
    }

    #[test]
    fn an_uncommitted_transaction_leaves_nothing_and_a_committed_one_keeps_all() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        let input = dir.path().join("in.obj");
        {
            let mut t = Transaction::begin(&input, &[&a]).unwrap();
            t.write_bytes(&a, b"x").unwrap();
        }
        assert!(!a.exists());
        let mut t = Transaction::begin(&input, &[&a, &b]).unwrap();
        t.write_bytes(&a, b"x").unwrap();
        t.write_bytes(&b, b"y").unwrap();
        assert_eq!(t.commit(), vec![a.clone(), b.clone()]);
        assert!(a.exists() && b.exists());
    }

    #[test]
    fn missing_folders_folders_and_unwritable_folders_are_refused_before_any_write() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.obj");
        let missing = dir.path().join("nodir/x.ply");
        let e = Transaction::begin(&input, &[&missing]).unwrap_err();
        assert!(e.is_usage(), "{e}");
        assert!(e.to_string().contains("does not exist"), "{e}");
        let e = Transaction::begin(&input, &[dir.path()]).unwrap_err();
        assert!(matches!(e, OutputError::IsFolder(_)) && e.is_usage(), "{e}");
        let slash = PathBuf::from(format!("{}/new/", dir.path().display()));
        assert!(matches!(
            check_destination(&slash),
            Err(OutputError::IsFolder(_))
        ));
        assert!(check_destination(&dir.path().join("fine.ply")).is_ok());
        assert_eq!(
            files_in(dir.path()),
            Vec::<String>::new(),
            "the probe stayed"
        );
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let ro = dir.path().join("ro");
            std::fs::create_dir(&ro).unwrap();
            std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
            // Root can write anywhere; the check is only meaningful for other users.
            let writable_anyway = std::fs::write(ro.join("t"), b"").is_ok();
            let e = check_destination(&ro.join("x.ply"));
            if writable_anyway {
                let _ = std::fs::remove_file(ro.join("t"));
                assert!(e.is_ok());
            } else {
                let e = e.unwrap_err();
                assert!(matches!(e, OutputError::FolderNotWritable { .. }) && !e.is_usage());
            }
        }
    }

    fn files_in(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn the_input_and_repeated_paths_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.obj");
        std::fs::write(&input, "v 0 0 0\n").unwrap();
        let a = dir.path().join("a.ply");
        let e = Transaction::begin(&input, &[&a, &input]).unwrap_err();
        assert!(matches!(e, OutputError::IsInput(_)) && e.is_usage());
        let e = Transaction::begin(&input, &[&a, &a]).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}: given for two outputs", a.display())
        );
    }
}
