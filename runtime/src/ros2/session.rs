//! Opening the Zenoh session of the bridge, the ROS 2 base back-end and the remote task client.

use std::path::Path;

use zenoh::Wait as _;

use crate::ros2::config::{ZenohConfig, ZenohMode};

/// Why a Zenoh session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// Zenoh's own configuration file was refused.
    #[error("{path}: {message}")]
    ConfigFile {
        /// The file.
        path: String,
        /// Zenoh's message (it names the position in the JSON5).
        message: String,
    },
    /// A setting of ours did not apply.
    #[error("zenoh setting {key}: {message}")]
    Setting {
        /// Zenoh's configuration key.
        key: &'static str,
        /// Zenoh's message.
        message: String,
    },
    /// Zenoh could not open the session (an endpoint in use, a bad address).
    #[error("could not open the Zenoh session: {0}")]
    Open(String),
}

/// Opens a session: Zenoh's own file first (TLS, access control, users), then `config`'s mode
/// and endpoints over it. Multicast scouting is off: what the session reaches is exactly what
/// the file lists, which is what a locked-down robot wants (a peer still learns the other peers
/// of its router by gossip).
pub fn open(config: &ZenohConfig) -> Result<zenoh::Session, SessionError> {
    let mut zenoh_config = if config.config_file.as_os_str().is_empty() {
        zenoh::Config::default()
    } else {
        load_file(&config.config_file)?
    };
    let mut set = |key: &'static str, value: String| {
        zenoh_config
            .insert_json5(key, &value)
            .map_err(|error| SessionError::Setting {
                key,
                message: error.to_string(),
            })
    };
    set("mode", json_string(config.mode.name()))?;
    set("listen/endpoints", json_list(&config.listen))?;
    set("connect/endpoints", json_list(&config.connect))?;
    set("scouting/multicast/enabled", "false".to_string())?;
    if config.mode == ZenohMode::Client {
        // A client whose router is not up yet keeps trying rather than failing its start.
        set("connect/exit_on_failure", "false".to_string())?;
    }
    set("connect/timeout_ms", "-1".to_string())?;
    zenoh::open(zenoh_config)
        .wait()
        .map_err(|error| SessionError::Open(error.to_string()))
}

fn load_file(path: &Path) -> Result<zenoh::Config, SessionError> {
    zenoh::Config::from_file(path).map_err(|error| SessionError::ConfigFile {
        path: path.display().to_string(),
        message: error.to_string(),
    })
}

fn json_string(text: &str) -> String {
    serde_json::Value::String(text.to_string()).to_string()
}

fn json_list(items: &[String]) -> String {
    serde_json::Value::from(items.to_vec()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_locked_down_example_is_a_zenoh_config_and_ours_apply_over_it() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/config/zenoh-fleet-locked.json5");
        let mut config = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(config.get_json("access_control/enabled").unwrap(), "true");
        assert_eq!(
            config.get_json("access_control/default_permission").unwrap(),
            "\"deny\""
        );
        config.insert_json5("mode", &json_string("peer")).unwrap();
        assert_eq!(config.get_json("mode").unwrap(), "\"peer\"");
    }

    #[test]
    fn a_broken_zenoh_file_is_named() {
        let path = std::env::temp_dir().join(format!("astron-zenoh-{}.json5", std::process::id()));
        std::fs::write(&path, "{ mode: ").unwrap();
        let error = load_file(&path).unwrap_err().to_string();
        assert!(error.contains(&path.display().to_string()), "{error}");
        std::fs::remove_file(&path).unwrap();
    }
}
