//! Reading an input file with a size limit, without ever blocking on something that is not a
//! regular file.
//!
//! Every file the planner loads (scenarios, knowledge) is read through [`read_limited`], and the
//! other crates' loaders may use it too. A path may name anything: a FIFO whose `open` waits for
//! a writer forever, `/dev/zero` that never ends, a directory, or a file far larger than any
//! sensible input. So the function
//!
//! 1. asks for the path's metadata first (following symlinks) and refuses anything but a regular
//!    file, and a regular file larger than the limit, before opening it;
//! 2. opens with `O_NONBLOCK` on Unix, so that if the path is swapped for a FIFO between the two
//!    steps the `open` returns at once instead of waiting for a writer (the flag changes nothing
//!    for a regular file);
//! 3. checks the opened file's own metadata (`fstat`) again, for the same reasons;
//! 4. reads at most `max_bytes + 1` bytes, so a file that grows while it is read, or one that
//!    reports a size of 0 like those under `/proc`, is still refused past the limit.

use std::fs::{File, Metadata, OpenOptions};
use std::io::{self, Read};
use std::path::Path;

/// What a path names when it is not a regular file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// A directory.
    Directory,
    /// A FIFO (named pipe).
    Fifo,
    /// A character device, like `/dev/zero`.
    CharacterDevice,
    /// A block device.
    BlockDevice,
    /// A Unix domain socket.
    Socket,
    /// Anything else that is not a regular file.
    Other,
}

impl FileKind {
    fn of(metadata: &Metadata) -> Option<Self> {
        let file_type = metadata.file_type();
        if file_type.is_file() {
            return None;
        }
        if file_type.is_dir() {
            return Some(FileKind::Directory);
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt as _;
            if file_type.is_fifo() {
                return Some(FileKind::Fifo);
            }
            if file_type.is_char_device() {
                return Some(FileKind::CharacterDevice);
            }
            if file_type.is_block_device() {
                return Some(FileKind::BlockDevice);
            }
            if file_type.is_socket() {
                return Some(FileKind::Socket);
            }
        }
        Some(FileKind::Other)
    }

    /// The kind with its article, for messages.
    pub fn describe(self) -> &'static str {
        match self {
            FileKind::Directory => "a directory",
            FileKind::Fifo => "a FIFO (named pipe)",
            FileKind::CharacterDevice => "a character device",
            FileKind::BlockDevice => "a block device",
            FileKind::Socket => "a socket",
            FileKind::Other => "not a regular file",
        }
    }
}

/// Why [`read_limited`] read nothing.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InputFileError {
    /// The file could not be opened, inspected or read (it does not exist, no permission, …).
    #[error("cannot read the file: {message}")]
    Io {
        /// The operating system's reason, for a caller that wants to tell "not found" apart.
        kind: io::ErrorKind,
        /// The operating system's message.
        message: String,
    },
    /// The path names something other than a regular file.
    #[error("cannot read the file: it is {}, not a regular file", .0.describe())]
    NotRegularFile(FileKind),
    /// The file is larger than the caller's limit.
    #[error("the file has at least {size} bytes, more than the limit of {max}")]
    TooLarge {
        /// The size found: the file's reported size, or the bytes read before giving up.
        size: u64,
        /// The limit.
        max: u64,
    },
}

impl From<io::Error> for InputFileError {
    fn from(error: io::Error) -> Self {
        InputFileError::Io {
            kind: error.kind(),
            message: error.to_string(),
        }
    }
}

/// The bytes of the regular file at `path`, at most `max_bytes` of them; see the module docs
/// for why this never blocks on a FIFO or a device.
///
/// ```
/// use planner::input_file::{read_limited, FileKind, InputFileError};
///
/// let error = read_limited(std::env::temp_dir().as_path(), 1024).unwrap_err();
/// assert_eq!(error, InputFileError::NotRegularFile(FileKind::Directory));
/// ```
pub fn read_limited(path: &Path, max_bytes: u64) -> Result<Vec<u8>, InputFileError> {
    let (file, metadata) = open_checked(path, max_bytes)?;
    // The reported size is a hint only (files under /proc report 0).
    let mut bytes = Vec::with_capacity(metadata.len().min(max_bytes) as usize);
    file.take(max_bytes.saturating_add(1)).read_to_end(&mut bytes)?;
    let read = bytes.len() as u64;
    if read > max_bytes {
        return Err(InputFileError::TooLarge {
            size: read,
            max: max_bytes,
        });
    }
    Ok(bytes)
}

/// The regular file at `path`, opened for reading, if it has at most `max_bytes`: for a file
/// read as a stream (a recording) rather than whole. Never blocks on a FIFO or a device.
pub fn open_regular(path: &Path, max_bytes: u64) -> Result<File, InputFileError> {
    open_checked(path, max_bytes).map(|(file, _)| file)
}

/// Checks the path's metadata, opens it without blocking, and checks the open file's (the
/// path may have been replaced in between).
fn open_checked(path: &Path, max_bytes: u64) -> Result<(File, Metadata), InputFileError> {
    check_metadata(&std::fs::metadata(path)?, max_bytes)?;
    let file = open_without_blocking(path)?;
    let metadata = file.metadata()?;
    check_metadata(&metadata, max_bytes)?;
    Ok((file, metadata))
}

/// A regular file no larger than `max_bytes`.
fn check_metadata(metadata: &Metadata, max_bytes: u64) -> Result<(), InputFileError> {
    if let Some(kind) = FileKind::of(metadata) {
        return Err(InputFileError::NotRegularFile(kind));
    }
    if metadata.len() > max_bytes {
        return Err(InputFileError::TooLarge {
            size: metadata.len(),
            max: max_bytes,
        });
    }
    Ok(())
}

fn open_without_blocking(path: &Path) -> io::Result<File> {
    let mut options = OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        options.custom_flags(libc::O_NONBLOCK);
    }
    options.open(path)
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;
    use std::process::Command;
    use std::sync::mpsc;
    use std::time::Duration;

    use super::*;

    /// A fresh folder under the system's temporary folder, removed on drop.
    struct Folder(PathBuf);

    impl Folder {
        fn new(name: &str) -> Self {
            let path = std::env::temp_dir().join(format!("planner-input-file-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&path);
            std::fs::create_dir_all(&path).unwrap();
            Self(path)
        }
    }

    impl Drop for Folder {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn small_regular_file_reads_whole_works() {
        let folder = Folder::new("small");
        let path = folder.0.join("a.json");
        std::fs::write(&path, b"{ }").unwrap();
        assert_eq!(read_limited(&path, 3).unwrap(), b"{ }");
    }

    #[test]
    fn file_over_the_limit_fails() {
        let folder = Folder::new("large");
        let path = folder.0.join("a.json");
        std::fs::write(&path, b"{ }").unwrap();
        assert_eq!(
            read_limited(&path, 2),
            Err(InputFileError::TooLarge { size: 3, max: 2 })
        );
        assert_eq!(
            read_limited(&path, 2).unwrap_err().to_string(),
            "the file has at least 3 bytes, more than the limit of 2"
        );
    }

    #[test]
    fn missing_file_and_directory_fail() {
        let folder = Folder::new("missing");
        let error = read_limited(&folder.0.join("nothing.json"), 10).unwrap_err();
        assert!(
            matches!(
                error,
                InputFileError::Io {
                    kind: io::ErrorKind::NotFound,
                    ..
                }
            ),
            "{error}"
        );
        assert_eq!(
            read_limited(&folder.0, 10),
            Err(InputFileError::NotRegularFile(FileKind::Directory))
        );
    }

    #[cfg(unix)]
    #[test]
    fn dev_zero_is_refused_unread_fails() {
        assert_eq!(
            read_limited(Path::new("/dev/zero"), 1 << 20),
            Err(InputFileError::NotRegularFile(FileKind::CharacterDevice))
        );
    }

    /// A FIFO with no writer would block `open` forever; the loader must answer at once. The
    /// read runs on a thread so that a regression fails the test instead of hanging it.
    #[cfg(unix)]
    #[test]
    fn fifo_is_refused_without_blocking_fails() {
        let folder = Folder::new("fifo");
        let path = folder.0.join("pipe.json");
        let status = Command::new("mkfifo").arg(&path).status().expect("mkfifo runs");
        assert!(status.success());
        let (sender, receiver) = mpsc::channel();
        let fifo = path.clone();
        std::thread::spawn(move || sender.send(read_limited(&fifo, 1 << 20)).unwrap());
        let result = receiver
            .recv_timeout(Duration::from_secs(30))
            .expect("read_limited returned instead of blocking on the FIFO");
        assert_eq!(result, Err(InputFileError::NotRegularFile(FileKind::Fifo)));
        // The opened file's own check refuses it too, should the path change after the first.
        let opened = open_without_blocking(&path).expect("O_NONBLOCK opens a FIFO without a writer");
        assert_eq!(
            check_metadata(&opened.metadata().unwrap(), 1 << 20),
            Err(InputFileError::NotRegularFile(FileKind::Fifo))
        );
    }

    /// Files under /proc report a size of 0 yet have content: the read itself is capped.
    #[cfg(target_os = "linux")]
    #[test]
    fn file_reporting_size_zero_is_capped_while_read_fails() {
        let path = Path::new("/proc/self/maps");
        assert_eq!(std::fs::metadata(path).unwrap().len(), 0);
        let error = read_limited(path, 16).unwrap_err();
        assert_eq!(error, InputFileError::TooLarge { size: 17, max: 16 });
    }
}
