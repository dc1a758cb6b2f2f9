//! Where one stack's iceoryx2 state lives, and the checks that make it ours.
//!
//! iceoryx2 keeps node and service files under a root folder (its default is `/tmp/iceoryx2`,
//! shared by every user of the machine) and its shared memory in `/dev/shm` under a name
//! prefix (default `iox2_`). Left at those defaults, another user who creates the folder first
//! (mode 0777) owns what the stack relies on, and iceoryx2 also reads `config/iceoryx2.toml`
//! from the working directory, so where a process was started would change where it looks.
//!
//! [`IpcRoot`] replaces both defaults with an explicit [`Config`] built here:
//!
//! - the root is `--ipc-root DIR`, else systemd's `$RUNTIME_DIRECTORY` (the units'
//!   `RuntimeDirectory=astron`: `/run/astron`), else `/tmp/astron-<uid>`; a missing root is
//!   created with mode 0700;
//! - a root that is a symbolic link, not a folder, not owned by this process's user, or
//!   writable by group or others is refused with an error naming the folder, its owner and
//!   what to do;
//! - the shared-memory prefix is `astron<uid>_<hash of the root>_`, so stacks under different
//!   roots never meet in `/dev/shm`, and an entry with that prefix owned by another user (a
//!   squatter who pre-created a segment's name) is refused at start-up; the one segment
//!   iceoryx2 makes world-writable (its node counter) is made private once a node exists;
//! - no configuration file is ever looked up. iceoryx2 falls back to its process-global config
//!   (and with it to the working directory) in one place, cleaning up a dead node whose details
//!   are unreadable; the first root a process opens is therefore also made the global config.
//!
//! Every process of one stack must use the same root: the supervisor passes its own to each
//! child (`--ipc-root`), and both systemd units name the same `RuntimeDirectory=`.

use std::fmt;
use std::io;
use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, FilePath, Path as IoxPath, SemanticString as _};

use crate::platform::os;

/// Longest root accepted, bytes: iceoryx2's paths are at most 255 bytes, and the deepest file
/// below the root (a node's details: `nodes/<39-digit id>/<prefix>node.details`) needs the rest.
pub const MAX_ROOT_LEN: usize = 100;

/// The folder of POSIX shared memory on Linux.
const SHARED_MEMORY_DIR: &str = "/dev/shm";

/// Why an IPC root was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IpcRootError {
    /// The path is empty, ends in `..`, or contains characters iceoryx2 refuses in paths.
    Invalid {
        /// The path as given.
        path: PathBuf,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The path is longer than [`MAX_ROOT_LEN`].
    TooLong {
        /// The path.
        path: PathBuf,
    },
    /// The root, its parent or `/dev/shm` could not be created or inspected.
    Io {
        /// The path.
        path: PathBuf,
        /// What was attempted.
        action: &'static str,
        /// The operating system's reason.
        reason: String,
    },
    /// The root is a symbolic link (which anyone who can write its folder could point elsewhere).
    Symlink {
        /// The link.
        path: PathBuf,
    },
    /// The root exists but is not a folder.
    NotDirectory {
        /// The path.
        path: PathBuf,
    },
    /// The root belongs to another user.
    NotOwned {
        /// The root.
        path: PathBuf,
        /// Its owner's uid.
        owner: u32,
        /// This process's effective uid.
        user: u32,
    },
    /// The root is writable by its group or by others.
    Writable {
        /// The root.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// A shared-memory entry with this root's prefix belongs to another user.
    ForeignSharedMemory {
        /// The entry in `/dev/shm`.
        path: PathBuf,
        /// Its owner's uid.
        owner: u32,
        /// This process's effective uid.
        user: u32,
    },
}

impl fmt::Display for IpcRootError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IpcRootError::Invalid { path, reason } => {
                write!(f, "iceoryx2 root {}: {reason}", path.display())
            }
            IpcRootError::TooLong { path } => write!(
                f,
                "iceoryx2 root {}: longer than {MAX_ROOT_LEN} bytes (iceoryx2's paths below it would not fit); choose a shorter --ipc-root",
                path.display()
            ),
            IpcRootError::Io {
                path,
                action,
                reason,
            } => write!(f, "iceoryx2 root: {action} {}: {reason}", path.display()),
            IpcRootError::Symlink { path } => write!(
                f,
                "iceoryx2 root {} is a symbolic link; refusing it (whoever can write its folder could point it elsewhere): pass the real folder with --ipc-root",
                path.display()
            ),
            IpcRootError::NotDirectory { path } => write!(
                f,
                "iceoryx2 root {} exists and is not a folder; remove it or choose another with --ipc-root",
                path.display()
            ),
            IpcRootError::NotOwned { path, owner, user } => write!(
                f,
                "iceoryx2 root {} belongs to uid {owner}, not to this process's user (uid {user}); \
                 its stack's shared memory is readable only by its owner. To join that stack, run as \
                 uid {owner} (e.g. `sudo -u '#{owner}' astron …`); otherwise, if nobody should own it, \
                 remove the folder, or use a root of your own with --ipc-root DIR",
                path.display()
            ),
            IpcRootError::Writable { path, mode } => write!(
                f,
                "iceoryx2 root {} is writable by group or others (mode {:04o}); anyone could plant or \
                 remove the stack's node and service files. `chmod 0700 {}` if its contents are \
                 yours, or use another root with --ipc-root DIR",
                path.display(),
                mode & 0o7777,
                path.display()
            ),
            IpcRootError::ForeignSharedMemory { path, owner, user } => write!(
                f,
                "shared memory {} carries this stack's prefix but belongs to uid {owner}, not to this \
                 process's user (uid {user}); another user may have pre-created it to break or read \
                 the stack: remove it (as root) or use another root with --ipc-root DIR",
                path.display()
            ),
        }
    }
}

impl std::error::Error for IpcRootError {}

/// One stack's iceoryx2 root: a checked folder of ours and the explicit iceoryx2 config that
/// uses it (see the module docs).
#[derive(Debug, Clone)]
pub struct IpcRoot {
    path: PathBuf,
    prefix: String,
    config: Config,
}

impl IpcRoot {
    /// The root named on the command line (`explicit`), else [`IpcRoot::default_path`]; opened
    /// with [`IpcRoot::open`].
    pub fn resolve(explicit: Option<&Path>) -> Result<Self, IpcRootError> {
        match explicit {
            Some(path) => Self::open(path),
            None => Self::open(&Self::default_path()),
        }
    }

    /// systemd's `$RUNTIME_DIRECTORY` (set by `RuntimeDirectory=`; the first entry if it names
    /// several), else `/tmp/astron-<uid>`.
    pub fn default_path() -> PathBuf {
        let systemd = std::env::var_os("RUNTIME_DIRECTORY").and_then(|value| {
            let value = value.to_string_lossy().into_owned();
            let first = value.split(':').next().unwrap_or("").to_string();
            (!first.is_empty()).then(|| PathBuf::from(first))
        });
        systemd.unwrap_or_else(|| PathBuf::from(format!("/tmp/astron-{}", os::effective_uid())))
    }

    /// Opens the root `path` (made absolute against the working directory): creates it with
    /// mode 0700 when missing, refuses it when it is not a folder of this user's that only this
    /// user can write, and refuses foreign shared memory with its prefix.
    pub fn open(path: &Path) -> Result<Self, IpcRootError> {
        let invalid = |reason| IpcRootError::Invalid {
            path: path.to_owned(),
            reason,
        };
        if path.as_os_str().is_empty() {
            return Err(invalid("empty path"));
        }
        let absolute = std::path::absolute(path).map_err(|error| IpcRootError::Io {
            path: path.to_owned(),
            action: "making absolute",
            reason: error.to_string(),
        })?;
        let name = absolute
            .file_name()
            .ok_or(invalid("the path must end in a folder name"))?;
        let parent = absolute.parent().unwrap_or(Path::new("/"));
        // The parent may be a link (`/var/run` → `/run`); the root itself may not.
        let parent = parent.canonicalize().map_err(|error| IpcRootError::Io {
            path: parent.to_owned(),
            action: "finding the folder of",
            reason: error.to_string(),
        })?;
        let root = parent.join(name);
        let text = root.to_str().ok_or(invalid("not UTF-8"))?.to_string();
        if text.len() > MAX_ROOT_LEN {
            return Err(IpcRootError::TooLong { path: root });
        }
        let iox_path = IoxPath::new(format!("{text}/").as_bytes())
            .map_err(|_| invalid("a character iceoryx2 refuses in paths"))?;

        match std::fs::DirBuilder::new().mode(0o700).create(&root) {
            Ok(()) => {}
            Err(error) if error.kind() == io::ErrorKind::AlreadyExists => {}
            Err(error) => {
                return Err(IpcRootError::Io {
                    path: root,
                    action: "creating",
                    reason: error.to_string(),
                })
            }
        }
        check_folder(&root)?;
        let user = os::effective_uid();
        let prefix = format!("astron{user}_{:08x}_", fnv1a32(text.as_bytes()));
        check_shared_memory(Path::new(SHARED_MEMORY_DIR), &prefix, user)?;

        let mut config = Config::default();
        config.global.set_root_path(&iox_path);
        config.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|_| invalid("a character iceoryx2 refuses in file names"))?;
        let root = Self {
            path: root,
            prefix,
            config,
        };
        root.make_global()?;
        Ok(root)
    }

    /// The root folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The prefix of this root's entries in `/dev/shm`.
    pub fn shared_memory_prefix(&self) -> &str {
        &self.prefix
    }

    /// The iceoryx2 config every node of this root is created with.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// Takes group and others' access from this root's entries in `/dev/shm`. iceoryx2 creates
    /// one of them (the node counter, `…node.<version>.global_mgmt`) readable and writable by
    /// everyone, so that users can share it; our prefix is per user, so nobody else needs it.
    /// Best effort: an entry that cannot be changed was not ours (and [`IpcRoot::open`] has
    /// refused foreign ones).
    pub(crate) fn tighten_shared_memory(&self) {
        use std::os::unix::fs::PermissionsExt as _;
        let Ok(entries) = std::fs::read_dir(SHARED_MEMORY_DIR) else {
            return;
        };
        for entry in entries.flatten() {
            if !entry.file_name().to_string_lossy().starts_with(&self.prefix) {
                continue;
            }
            if let Ok(metadata) = entry.metadata() {
                if metadata.file_type().is_file() && metadata.mode() & 0o077 != 0 {
                    let mode = std::fs::Permissions::from_mode(metadata.mode() & 0o700);
                    let _ = std::fs::set_permissions(entry.path(), mode);
                }
            }
        }
    }

    /// Makes this root iceoryx2's process-global config, once per process, so that iceoryx2's
    /// one internal fallback to it (cleaning up a dead node without readable details) does not
    /// look for a config file in the working directory, the home folder or `/etc`. The only
    /// setter iceoryx2 offers reads a file: a private one in the root, removed at once.
    fn make_global(&self) -> Result<(), IpcRootError> {
        static DONE: OnceLock<()> = OnceLock::new();
        static SEQUENCE: AtomicU64 = AtomicU64::new(0);
        if DONE.get().is_some() {
            return Ok(());
        }
        let file = self.path.join(format!(
            ".iceoryx2-{}-{}.toml",
            std::process::id(),
            SEQUENCE.fetch_add(1, Ordering::Relaxed)
        ));
        let io_error = |action: &'static str, file: &Path| {
            let file = file.to_owned();
            move |error: io::Error| IpcRootError::Io {
                path: file,
                action,
                reason: error.to_string(),
            }
        };
        let root_text = format!("{}/", self.path.display());
        let contents = format!(
            "# astron's iceoryx2 config for pid {}; read once and removed\n[global]\nroot-path = \"{}\"\nprefix = \"{}\"\n",
            std::process::id(),
            toml_escape(&root_text),
            toml_escape(&self.prefix)
        );
        std::fs::write(&file, contents).map_err(io_error("writing", &file))?;
        let loaded = FilePath::new(file.to_string_lossy().as_bytes())
            .ok()
            .and_then(|path| Config::setup_global_config_from_file(&path).ok())
            .map(|global| global.global.root_path() == self.config.global.root_path());
        std::fs::remove_file(&file).map_err(io_error("removing", &file))?;
        match loaded {
            // `false`: another thread set it first, with another root; our nodes still use ours.
            Some(_) => {
                let _ = DONE.set(());
                Ok(())
            }
            None => Err(IpcRootError::Io {
                path: file,
                action: "loading the generated iceoryx2 config",
                reason: "iceoryx2 refused it".to_string(),
            }),
        }
    }
}

/// Refuses a root that is a link, not a folder, not ours, or writable by others.
fn check_folder(root: &Path) -> Result<(), IpcRootError> {
    let metadata = std::fs::symlink_metadata(root).map_err(|error| IpcRootError::Io {
        path: root.to_owned(),
        action: "inspecting",
        reason: error.to_string(),
    })?;
    if metadata.file_type().is_symlink() {
        return Err(IpcRootError::Symlink {
            path: root.to_owned(),
        });
    }
    if !metadata.is_dir() {
        return Err(IpcRootError::NotDirectory {
            path: root.to_owned(),
        });
    }
    let user = os::effective_uid();
    if metadata.uid() != user {
        return Err(IpcRootError::NotOwned {
            path: root.to_owned(),
            owner: metadata.uid(),
            user,
        });
    }
    if metadata.mode() & 0o022 != 0 {
        return Err(IpcRootError::Writable {
            path: root.to_owned(),
            mode: metadata.mode(),
        });
    }
    Ok(())
}

/// Refuses an entry of `folder` named with `prefix` that another user owns. (A folder that
/// does not exist holds no squatter.)
fn check_shared_memory(folder: &Path, prefix: &str, user: u32) -> Result<(), IpcRootError> {
    let entries = match std::fs::read_dir(folder) {
        Ok(entries) => entries,
        Err(error) if error.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(error) => {
            return Err(IpcRootError::Io {
                path: folder.to_owned(),
                action: "listing",
                reason: error.to_string(),
            })
        }
    };
    for entry in entries.flatten() {
        if !entry.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        // Not following links: a link's own owner is who planted it.
        let Ok(metadata) = entry.metadata() else {
            continue; // removed meanwhile
        };
        if metadata.uid() != user {
            return Err(IpcRootError::ForeignSharedMemory {
                path: entry.path(),
                owner: metadata.uid(),
                user,
            });
        }
    }
    Ok(())
}

/// A TOML basic string's contents: backslash, quote and control characters escaped.
fn toml_escape(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for character in text.chars() {
        match character {
            '\\' => escaped.push_str("\\\\"),
            '"' => escaped.push_str("\\\""),
            c if c.is_control() => escaped.push_str(&format!("\\u{:04X}", c as u32)),
            c => escaped.push(c),
        }
    }
    escaped
}

/// FNV-1a, 32 bits: a short, stable name part for a root (not a security measure; the owner
/// check is).
fn fnv1a32(bytes: &[u8]) -> u32 {
    bytes.iter().fold(0x811c_9dc5u32, |hash, byte| {
        (hash ^ u32::from(*byte)).wrapping_mul(0x0100_0193)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt as _;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "astron-root-{tag}-{}-{}",
            std::process::id(),
            os::monotonic_ns() % 1_000_000_007
        ));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn a_missing_root_is_created_private_and_gives_a_prefix_of_its_own() {
        let dir = scratch("new");
        let root = IpcRoot::open(&dir).unwrap();
        let mode = std::fs::metadata(root.path()).unwrap().mode();
        assert_eq!(mode & 0o777, 0o700);
        assert_eq!(
            root.config().global.root_path().to_string(),
            format!("{}/", dir.display())
        );
        let other = IpcRoot::open(&dir.with_extension("other")).unwrap();
        assert_ne!(root.shared_memory_prefix(), other.shared_memory_prefix());
        // Opening again (a second process of the stack) agrees on everything.
        assert_eq!(IpcRoot::open(&dir).unwrap().config(), root.config());
        let _ = std::fs::remove_dir_all(&dir);
        let _ = std::fs::remove_dir_all(dir.with_extension("other"));
    }

    #[test]
    fn a_root_writable_by_others_is_refused_with_what_to_do() {
        let dir = scratch("loose");
        std::fs::create_dir(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
        let error = IpcRoot::open(&dir).unwrap_err();
        assert!(matches!(error, IpcRootError::Writable { .. }), "{error}");
        assert!(error.to_string().contains("chmod 0700"), "{error}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_root_of_another_user_is_refused_naming_the_owner() {
        // As root: a folder handed to `nobody`; as anyone else: `/usr`, which root owns.
        let (dir, owner) = if os::effective_uid() == 0 {
            let dir = scratch("foreign");
            std::fs::create_dir(&dir).unwrap();
            std::os::unix::fs::chown(&dir, Some(65534), Some(65534)).unwrap();
            (dir, 65534)
        } else {
            (PathBuf::from("/usr"), 0)
        };
        let error = IpcRoot::open(&dir).unwrap_err();
        assert_eq!(
            error,
            IpcRootError::NotOwned {
                path: dir.clone(),
                owner,
                user: os::effective_uid()
            }
        );
        assert!(
            error.to_string().contains(&format!("belongs to uid {owner}")),
            "{error}"
        );
        if owner != 0 {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }

    #[test]
    fn a_link_or_a_file_as_root_is_refused() {
        let dir = scratch("link");
        std::fs::create_dir(&dir).unwrap();
        let link = dir.join("root");
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        assert!(matches!(IpcRoot::open(&link), Err(IpcRootError::Symlink { .. })));
        let file = dir.join("file");
        std::fs::write(&file, "").unwrap();
        assert!(matches!(
            IpcRoot::open(&file),
            Err(IpcRootError::NotDirectory { .. })
        ));
        let long = dir.join("x".repeat(MAX_ROOT_LEN));
        assert!(matches!(IpcRoot::open(&long), Err(IpcRootError::TooLong { .. })));
        assert!(matches!(
            IpcRoot::open(&dir.join("a\"b")),
            Err(IpcRootError::Invalid { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn shared_memory_with_our_prefix_owned_by_another_user_is_refused() {
        let folder = scratch("shm");
        std::fs::create_dir(&folder).unwrap();
        let mine = folder.join("astron7_00000000_mine");
        std::fs::write(&mine, "").unwrap();
        let user = os::effective_uid();
        assert_eq!(check_shared_memory(&folder, "astron7_00000000_", user), Ok(()));
        // The same entry judged as if we were someone else.
        let error = check_shared_memory(&folder, "astron7_00000000_", user + 1).unwrap_err();
        assert!(
            matches!(&error, IpcRootError::ForeignSharedMemory { path, owner, .. } if *path == mine && *owner == user),
            "{error}"
        );
        // Other prefixes are none of our business.
        assert_eq!(check_shared_memory(&folder, "iox2_", user + 1), Ok(()));
        let _ = std::fs::remove_dir_all(&folder);
    }

    #[test]
    fn toml_strings_are_escaped() {
        assert_eq!(toml_escape(r#"/a\b"c"#), r#"/a\\b\"c"#);
        assert_eq!(toml_escape("a\u{7f}"), "a\\u007F");
    }
}
