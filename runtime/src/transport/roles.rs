//! One robot, one stack: at most one live process holds each [`Role`] of a robot under one
//! IPC root.
//!
//! A role is held by an exclusive `flock` on `<root>/roles/<robot>.<role>.lock`, taken before
//! the process creates its node. The kernel releases the lock when the process ends, however it
//! ends, so a crashed holder never blocks its restart and there is nothing stale to clean; and
//! two processes starting at the same instant cannot both win, as they could by each listing
//! the nodes first. The holder writes its pid into the file and names its iceoryx2 node
//! `astron/<robot>/<role>` ([`Role::node_name`]), so a refused process can say who holds the
//! role (from the pid and iceoryx2's list of live nodes), and the base driver can tell the
//! runtime's `cmd_vel` publisher from any other.

use std::fmt;
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read as _, Seek as _, SeekFrom, Write as _};
use std::os::unix::fs::{DirBuilderExt as _, MetadataExt as _, OpenOptionsExt as _};
use std::path::PathBuf;

use iceoryx2::node::NodeView as _;
use iceoryx2::prelude::*;

use super::root::IpcRoot;
use super::IpcError;

/// What a process is to its robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `astron run`: the only publisher of `base/cmd_vel` the base driver obeys.
    Runtime,
    /// `astron base-driver`.
    BaseDriver,
    /// `astron record`.
    Recorder,
    /// `astron sim-world`: the simulated sensors and executives.
    SimWorld,
    /// `astron demo`: the supervisor of a simulated stack.
    Demo,
    /// `astron bridge`: the ROS 2 bridge.
    Bridge,
}

impl Role {
    /// The role's name in node names, lock files and messages.
    pub const fn name(self) -> &'static str {
        match self {
            Role::Runtime => "runtime",
            Role::BaseDriver => "base-driver",
            Role::Recorder => "recorder",
            Role::SimWorld => "sim-world",
            Role::Demo => "demo",
            Role::Bridge => "bridge",
        }
    }

    /// The iceoryx2 node name of the role's holder: `astron/<robot>/<role>`.
    pub fn node_name(self, robot: &str) -> String {
        format!("astron/{robot}/{}", self.name())
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Who holds a role, as far as can be told.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RoleHolder {
    /// The holder's pid (from the lock file; `None` while it is still starting).
    pub pid: Option<u32>,
    /// Its live iceoryx2 node, if it has one yet: the node name and the executable.
    pub node: Option<(String, String)>,
}

impl fmt::Display for RoleHolder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.pid, &self.node) {
            (Some(pid), Some((node, executable))) => {
                write!(f, "pid {pid} ({executable}, node {node})")
            }
            (Some(pid), None) => write!(f, "pid {pid}"),
            (None, Some((node, executable))) => write!(f, "{executable} (node {node})"),
            (None, None) => f.write_str("a process that is still starting"),
        }
    }
}

/// A role another live process holds: who, for which robot, under which root.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoleTaken {
    /// The robot.
    pub robot: String,
    /// The role.
    pub role: Role,
    /// The IPC root both use.
    pub root: PathBuf,
    /// Who holds it.
    pub holder: RoleHolder,
}

/// The held role: the locked file, kept open for the life of the process and removed when the
/// claim is dropped (a killed holder leaves it behind, unlocked, for the next one to reuse).
#[derive(Debug)]
pub struct RoleClaim {
    _file: File,
    path: PathBuf,
    role: Role,
}

impl Drop for RoleClaim {
    fn drop(&mut self) {
        // Removed while still locked: whoever opened it meanwhile finds, once it has the lock,
        // that the path no longer names its file, and starts over (see `claim`).
        let _ = std::fs::remove_file(&self.path);
    }
}

impl RoleClaim {
    /// The role held.
    pub fn role(&self) -> Role {
        self.role
    }
}

/// Robot names become file names and node names: letters, digits, `.`, `_`, `-`, at most 64,
/// not starting with a dot.
pub fn check_robot_name(robot: &str) -> Result<(), IpcError> {
    let valid = !robot.is_empty()
        && robot.len() <= 64
        && !robot.starts_with('.')
        && robot
            .bytes()
            .all(|byte| byte.is_ascii_alphanumeric() || matches!(byte, b'.' | b'_' | b'-'));
    if valid {
        Ok(())
    } else {
        Err(IpcError::RobotName(robot.to_string()))
    }
}

fn lock_path(root: &IpcRoot, robot: &str, role: Role) -> PathBuf {
    root.path()
        .join("roles")
        .join(format!("{robot}.{}.lock", role.name()))
}

fn open_lock(root: &IpcRoot, robot: &str, role: Role) -> Result<File, IpcError> {
    check_robot_name(robot)?;
    let path = lock_path(root, robot, role);
    let io_error = |error: std::io::Error| IpcError::RoleLock {
        path: path.clone(),
        reason: error.to_string(),
    };
    if let Some(folder) = path.parent() {
        match std::fs::DirBuilder::new().mode(0o700).create(folder) {
            Ok(()) => {}
            Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(error) => return Err(io_error(error)),
        }
    }
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .mode(0o600)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(&path)
        .map_err(io_error)
}

/// Takes `role` for `robot` under `root`, or says who holds it.
pub fn claim(root: &IpcRoot, robot: &str, role: Role) -> Result<RoleClaim, IpcError> {
    let path = lock_path(root, robot, role);
    // A lock on a file its last holder removed meanwhile guards nothing: start over. Each
    // round needs a holder to release and remove the file in between, so few are needed.
    for _ in 0..16 {
        let mut file = open_lock(root, robot, role)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(IpcError::RoleTaken(Box::new(RoleTaken {
                    robot: robot.to_string(),
                    role,
                    root: root.path().to_owned(),
                    holder: holder(root, robot, role, &mut file),
                })))
            }
            Err(TryLockError::Error(error)) => {
                return Err(IpcError::RoleLock {
                    path,
                    reason: error.to_string(),
                })
            }
        }
        let locked = file.metadata().map(|metadata| metadata.ino()).ok();
        let named = std::fs::symlink_metadata(&path)
            .map(|metadata| metadata.ino())
            .ok();
        if locked.is_none() || locked != named {
            continue;
        }
        // The pid is for the message of whoever is refused next; a failure to write it costs
        // only that message its pid.
        let _ = file
            .set_len(0)
            .and_then(|()| file.write_all(std::process::id().to_string().as_bytes()));
        return Ok(RoleClaim {
            _file: file,
            path,
            role,
        });
    }
    Err(IpcError::RoleLock {
        path,
        reason: "its holders kept replacing it".to_string(),
    })
}

/// Whether `role` for `robot` is free now (the supervisor checks its children's roles before
/// it starts any of them); does not keep it.
pub fn probe(root: &IpcRoot, robot: &str, role: Role) -> Result<(), IpcError> {
    claim(root, robot, role).map(drop)
}

/// Who holds the role: the pid in the lock file, and the live node of that name (dead nodes
/// are no holders: iceoryx2 reports them dead, and they are cleaned when the next node starts).
fn holder(root: &IpcRoot, robot: &str, role: Role, file: &mut File) -> RoleHolder {
    let mut text = String::new();
    let pid = file
        .seek(SeekFrom::Start(0))
        .and_then(|_| file.read_to_string(&mut text))
        .ok()
        .and_then(|_| text.trim().parse::<u32>().ok());
    let name = role.node_name(robot);
    let mut node = None;
    let _ = Node::<ipc::Service>::list(root.config(), |state| {
        if let NodeState::Alive(view) = state {
            if let Some(details) = view.details() {
                let same_pid = pid.is_none_or(|pid| details.process_id().value() as u32 == pid);
                if details.name().as_str() == name && same_pid {
                    node = Some((name.clone(), details.executable().to_string()));
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    });
    RoleHolder { pid, node }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_root() -> IpcRoot {
        IpcRoot::resolve(None).unwrap()
    }

    fn robot(tag: &str) -> String {
        format!(
            "roles-{tag}-{}-{}",
            std::process::id(),
            crate::platform::os::monotonic_ns() % 1_000_000_007
        )
    }

    #[test]
    fn a_held_role_is_refused_naming_the_holder_and_free_again_once_released() {
        let root = test_root();
        let robot = robot("held");
        let first = claim(&root, &robot, Role::Recorder).unwrap();
        assert_eq!(first.role(), Role::Recorder);
        // flock locks belong to the open file, so a second open in this process is refused
        // like another process would be.
        let error = claim(&root, &robot, Role::Recorder).unwrap_err();
        let IpcError::RoleTaken(taken) = &error else {
            panic!("{error}");
        };
        assert_eq!(
            (taken.role, taken.holder.pid),
            (Role::Recorder, Some(std::process::id()))
        );
        let message = error.to_string();
        assert!(
            message.contains(&robot) && message.contains("recorder"),
            "{message}"
        );
        // Other roles of the robot, and the same role of another robot, are free.
        claim(&root, &robot, Role::Runtime).unwrap();
        probe(&root, &format!("{robot}-2"), Role::Recorder).unwrap();
        drop(first);
        assert!(
            !lock_path(&root, &robot, Role::Recorder).exists(),
            "removed with its claim"
        );
        probe(&root, &robot, Role::Recorder).unwrap();
    }

    #[test]
    fn robot_names_that_are_not_plain_file_names_are_refused() {
        for name in ["", "../etc", "a/b", ".hidden", "robot one", &"r".repeat(65)] {
            assert_eq!(check_robot_name(name), Err(IpcError::RobotName(name.to_string())));
        }
        check_robot_name("demo-1234_robot.2").unwrap();
    }
}
