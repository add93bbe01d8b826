//! A sealed private copy of a bag, so that nobody can truncate what the reader has mapped.
//!
//! `rosbag` memory-maps the file it reads. A mapped file that another process truncates while
//! it is read (a recorder restarted on the same name, a copy overwritten, `truncate -s`) makes
//! the next access past the new end a SIGBUS, which ends the daemon: no error, no summary. The
//! structural check (`bag_check`) cannot help, since the file may change after it. So the
//! reader copies the file once into an anonymous memory file (`memfd_create`), seals it against
//! shrinking, growing and writing, and checks and maps that copy. A truncation of the user's
//! file during the copy gives a short copy, which the check then names as truncated.
//!
//! Cost: the file's size in memory while it is read (the mapping of the file itself was as
//! large, and `mlockall` locks either); the copy is made in the kernel (`copy_file_range`).

use std::fs::File;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};

use super::error::InputError;

/// The sealed copy: its descriptor and the `/proc/self/fd` path that opens it again.
pub(crate) struct BagSnapshot {
    file: File,
    proc_path: PathBuf,
}

impl BagSnapshot {
    /// Copies `path` into a sealed memory file; errors name `path`.
    pub(crate) fn take(path: &Path) -> Result<Self, InputError> {
        let io = |op, source| InputError::Io { path: path.into(), op, source };
        let mut src = File::open(path).map_err(|e| io("open", e))?;
        let mut file = memfd().map_err(|e| io("create a memory file for", e))?;
        std::io::copy(&mut src, &mut file).map_err(|e| io("copy", e))?;
        seal(&file).map_err(|e| io("seal the copy of", e))?;
        let proc_path = PathBuf::from(format!("/proc/self/fd/{}", file.as_raw_fd()));
        Ok(Self { file, proc_path })
    }

    /// The copy, for reads that seek (the structural check).
    pub(crate) fn file(&mut self) -> &mut File {
        &mut self.file
    }

    /// A path that opens the copy (for readers that take a path, like `rosbag`).
    pub(crate) fn proc_path(&self) -> &Path {
        &self.proc_path
    }
}

/// An empty anonymous memory file that accepts seals, closed on exec.
fn memfd() -> std::io::Result<File> {
    // SAFETY: the name is a NUL-terminated literal that outlives the call; the flags are valid
    // for memfd_create(2); the return value is checked before it is used as a descriptor.
    let fd =
        unsafe { libc::memfd_create(c"strokerd-bag".as_ptr(), libc::MFD_CLOEXEC | libc::MFD_ALLOW_SEALING) };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `fd` was just returned by memfd_create and is owned by nothing else.
    Ok(File::from(unsafe { OwnedFd::from_raw_fd(fd) }))
}

/// Forbids every later change of the copy's size or bytes (and further seal changes).
fn seal(file: &File) -> std::io::Result<()> {
    let seals = libc::F_SEAL_SHRINK | libc::F_SEAL_GROW | libc::F_SEAL_WRITE | libc::F_SEAL_SEAL;
    // SAFETY: `file` is an open memfd created with MFD_ALLOW_SEALING; F_ADD_SEALS takes an int
    // argument and touches no memory of ours; the result is checked.
    let r = unsafe { libc::fcntl(file.as_raw_fd(), libc::F_ADD_SEALS, seals) };
    if r < 0 { Err(std::io::Error::last_os_error()) } else { Ok(()) }
}
