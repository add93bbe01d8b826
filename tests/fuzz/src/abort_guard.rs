//! Inputs that abort the process (a failed huge allocation, a stack overflow) cannot be caught
//! with `catch_unwind`. Once armed, a SIGABRT handler writes the input being run to a file
//! opened in advance, then lets the abort proceed; the supervisor (`strokerd-fuzz` without
//! `--child`) finds the file, keeps it as the crash input and restarts the target.

use std::ffi::CString;
use std::path::Path;
use std::sync::atomic::{AtomicI32, AtomicPtr, AtomicUsize, Ordering};

static FD: AtomicI32 = AtomicI32::new(-1);
static PTR: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
static LEN: AtomicUsize = AtomicUsize::new(0);

/// Records the input about to run (no-op cost: two atomic stores).
pub fn set_current(input: &[u8]) {
    LEN.store(0, Ordering::SeqCst);
    PTR.store(input.as_ptr().cast_mut(), Ordering::SeqCst);
    LEN.store(input.len(), Ordering::SeqCst);
}

/// No input is running.
pub fn clear_current() {
    LEN.store(0, Ordering::SeqCst);
    PTR.store(std::ptr::null_mut(), Ordering::SeqCst);
}

extern "C" fn on_abort(_sig: libc::c_int) {
    let fd = FD.load(Ordering::SeqCst);
    let (ptr, len) = (PTR.load(Ordering::SeqCst), LEN.load(Ordering::SeqCst));
    // SAFETY: write(2), signal(2) and raise(3) are async-signal-safe; `ptr`/`len` describe the
    // engine's input buffer, alive while the input runs (the only time abort can come from it).
    unsafe {
        if fd >= 0 && !ptr.is_null() {
            let mut off = 0;
            while off < len {
                let n = libc::write(fd, ptr.add(off).cast(), len - off);
                if n <= 0 {
                    break;
                }
                off += n as usize;
            }
            libc::fsync(fd);
        }
        libc::signal(libc::SIGABRT, libc::SIG_DFL);
        libc::raise(libc::SIGABRT);
    }
}

/// Arms the handler: an abort writes the running input to `path` (created empty now).
pub fn arm(path: &Path) -> std::io::Result<()> {
    let c = CString::new(path.as_os_str().as_encoded_bytes())
        .map_err(|_| std::io::Error::other("path has a NUL byte"))?;
    // SAFETY: open(2) on a NUL-terminated path we own; the fd is kept for the process's life.
    let fd = unsafe {
        libc::open(c.as_ptr(), libc::O_WRONLY | libc::O_CREAT | libc::O_TRUNC | libc::O_CLOEXEC, 0o644)
    };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    FD.store(fd, Ordering::SeqCst);
    // SAFETY: installs a handler that only makes async-signal-safe calls (see `on_abort`).
    let prev = unsafe { libc::signal(libc::SIGABRT, on_abort as *const () as libc::sighandler_t) };
    if prev == libc::SIG_ERR {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}
