//! Zenoh sessions of the vessel and of the shore: explicit TCP endpoints, no multicast
//! scouting (a boat's network is not to be discovered by whoever is on it),
//! user/password authentication when credentials are given.

use std::path::Path;

use zenoh::{Config, Session, Wait};

/// Why a session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error("zenoh configuration `{key}`: {why}")]
    Config { key: String, why: String },
    #[error("credentials file {path}: {why}")]
    Credentials { path: String, why: String },
    #[error("cannot open the zenoh session ({what}): {why}")]
    Open { what: String, why: String },
}

/// Who this session is to the other side.
#[derive(Debug, Clone, Default)]
pub struct Endpoints {
    pub listen: Vec<String>,
    pub connect: Vec<String>,
}

fn insert(config: &mut Config, key: &str, value: String) -> Result<(), SessionError> {
    config
        .insert_json5(key, &value)
        .map_err(|e| SessionError::Config {
            key: key.into(),
            why: e.to_string(),
        })
}

fn json_list(items: &[String]) -> String {
    serde_json::to_string(items).expect("strings serialise")
}

/// The configuration both sides share: peer or client mode, the endpoints, nothing
/// discovered.
fn base(mode: &str, endpoints: &Endpoints) -> Result<Config, SessionError> {
    let mut config = Config::default();
    insert(&mut config, "mode", format!("\"{mode}\""))?;
    insert(
        &mut config,
        "listen/endpoints",
        json_list(&endpoints.listen),
    )?;
    insert(
        &mut config,
        "connect/endpoints",
        json_list(&endpoints.connect),
    )?;
    insert(&mut config, "scouting/multicast/enabled", "false".into())?;
    Ok(config)
}

/// The vessel's session: listens; with a dictionary, every peer must authenticate
/// against it (Zenoh refuses the others at the handshake).
pub fn vessel_config(
    endpoints: &Endpoints,
    dictionary: Option<&Path>,
) -> Result<Config, SessionError> {
    let mut config = base("peer", endpoints)?;
    if let Some(path) = dictionary {
        check_dictionary(path)?;
        insert(
            &mut config,
            "transport/auth/usrpwd/dictionary_file",
            serde_json::to_string(&path.display().to_string()).expect("string"),
        )?;
    }
    Ok(config)
}

/// A shore's session: a client of the vessel's endpoint, with a user and password
/// from `credentials` (one `user:password` line) if given.
pub fn shore_config(endpoint: &str, credentials: Option<&Path>) -> Result<Config, SessionError> {
    let endpoints = Endpoints {
        listen: Vec::new(),
        connect: vec![endpoint.to_owned()],
    };
    let mut config = base("client", &endpoints)?;
    if let Some(path) = credentials {
        let (user, password) = read_credentials(path)?;
        let quote = |s: &str| serde_json::to_string(s).expect("string");
        insert(&mut config, "transport/auth/usrpwd/user", quote(&user))?;
        insert(
            &mut config,
            "transport/auth/usrpwd/password",
            quote(&password),
        )?;
    }
    Ok(config)
}

pub fn open(config: Config, what: &str) -> Result<Session, SessionError> {
    zenoh::open(config).wait().map_err(|e| SessionError::Open {
        what: what.into(),
        why: e.to_string(),
    })
}

fn credentials_error(path: &Path, why: impl Into<String>) -> SessionError {
    SessionError::Credentials {
        path: path.display().to_string(),
        why: why.into(),
    }
}

/// The first `user:password` line of a file (blank lines and `#` comments skipped).
pub fn read_credentials(path: &Path) -> Result<(String, String), SessionError> {
    let text = std::fs::read_to_string(path).map_err(|e| credentials_error(path, e.to_string()))?;
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .ok_or_else(|| credentials_error(path, "holds no user:password line"))?;
    parse_pair(line).ok_or_else(|| credentials_error(path, "expected user:password"))
}

fn parse_pair(line: &str) -> Option<(String, String)> {
    let (user, password) = line.split_once(':')?;
    (!user.is_empty() && !password.is_empty()).then(|| (user.to_owned(), password.to_owned()))
}

/// A dictionary Zenoh would refuse (or that others could read) is an error here, with
/// the file named, rather than a session that fails later.
fn check_dictionary(path: &Path) -> Result<(), SessionError> {
    use std::os::unix::fs::PermissionsExt;
    let meta = std::fs::metadata(path).map_err(|e| credentials_error(path, e.to_string()))?;
    if meta.permissions().mode() & 0o077 != 0 {
        return Err(credentials_error(
            path,
            "readable by others: chmod 600 it (it holds passwords)",
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| credentials_error(path, e.to_string()))?;
    let mut users = 0;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        parse_pair(line).ok_or_else(|| {
            credentials_error(path, format!("line {}: expected user:password", n + 1))
        })?;
        users += 1;
    }
    if users == 0 {
        return Err(credentials_error(path, "names no user"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn credentials_are_read_and_bad_files_named() {
        let dir = std::env::temp_dir().join(format!("shore-cred-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("shore.txt");
        std::fs::write(&file, "# the shore\n\nskipper:s3cret\n").unwrap();
        assert_eq!(
            read_credentials(&file).unwrap(),
            ("skipper".into(), "s3cret".into())
        );
        std::fs::write(&file, "skipper\n").unwrap();
        assert!(read_credentials(&file)
            .unwrap_err()
            .to_string()
            .contains("user:password"));
        use std::os::unix::fs::PermissionsExt;
        std::fs::write(&file, "a:b\n").unwrap();
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o644)).unwrap();
        assert!(check_dictionary(&file)
            .unwrap_err()
            .to_string()
            .contains("chmod 600"));
        std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o600)).unwrap();
        assert!(check_dictionary(&file).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
