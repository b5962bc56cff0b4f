//! Zenoh sessions for the two nodes: endpoints, key expressions, authentication and access
//! control.
//!
//! # Key expressions
//!
//! For a robot with key prefix `P` (default `easc/<robot>`, or `deployment.key_prefix` of the
//! model):
//!
//! | key | direction | payload |
//! |---|---|---|
//! | `P/down/setpoint` | sequence → loop | [`easc_wire::Down`]: setpoint, `ΔH_budget`, ledger totals |
//! | `P/up/state` | loop → sequence (and monitors) | [`easc_wire::Up`]: feedback, energy state, ledger |
//!
//! # Endpoints
//!
//! With no configuration both nodes run in peer mode on loopback: the loop listens on
//! `tcp/127.0.0.1:7450`, the sequence on `tcp/127.0.0.1:7451`, and each connects to the other
//! (either may start first). Multicast scouting is off (only loopback traffic). `--listen`,
//! `--connect` or a Zenoh configuration file (`--zenoh-config`, or `deployment.config_file`
//! in the model) replace these for several machines.
//!
//! # Security
//!
//! With credentials (`--user`, `--password-file`, `--users-file`) a node authenticates with
//! Zenoh's user/password scheme, accepts only peers listed in the users file, and enables
//! Zenoh access control with default *deny*: only user `sequence` may put on `P/down/**`, only
//! user `loop` on `P/up/**`; `monitor` may subscribe to both and put nothing.

use crate::error::{NetError, Result};
use serde_json::{json, Value};
use std::path::PathBuf;

/// Default loop endpoint.
pub const DEFAULT_LOOP_ENDPOINT: &str = "tcp/127.0.0.1:7450";
/// Default sequence endpoint.
pub const DEFAULT_SEQUENCE_ENDPOINT: &str = "tcp/127.0.0.1:7451";

/// Which node a session is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The sequence controller (EaSC).
    Sequence,
    /// The loop controller and robot.
    Loop,
    /// A read-only observer.
    Monitor,
}

impl Role {
    /// The user name this role authenticates as.
    pub fn user(self) -> &'static str {
        match self {
            Role::Sequence => "sequence",
            Role::Loop => "loop",
            Role::Monitor => "monitor",
        }
    }
}

/// The key expressions of one robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    /// Prefix, e.g. `easc/cart`.
    pub prefix: String,
    /// `prefix/down/setpoint`.
    pub down: String,
    /// `prefix/up/state`.
    pub up: String,
}

impl Keys {
    /// Keys under `prefix` (no trailing slash, no wildcards).
    pub fn new(prefix: &str) -> Result<Self> {
        let p = prefix.trim_end_matches('/');
        if p.is_empty() || p.contains(['*', '$', '?', '#', ' ']) || p.starts_with('/') {
            return Err(NetError::InvalidOption {
                name: "key prefix",
                value: prefix.to_string(),
                expected: "a key expression without wildcards, e.g. easc/cart",
            });
        }
        Ok(Self {
            prefix: p.to_string(),
            down: format!("{p}/down/setpoint"),
            up: format!("{p}/up/state"),
        })
    }
}

/// User/password credentials of a node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Credentials {
    /// User name.
    pub user: String,
    /// Password.
    pub password: String,
    /// `user:password` lines of the peers accepted.
    pub users_file: PathBuf,
}

/// How a node reaches its peers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NetOptions {
    /// Endpoints to listen on (empty: the role's default).
    pub listen: Vec<String>,
    /// Endpoints to connect to (empty: the other role's default).
    pub connect: Vec<String>,
    /// A Zenoh configuration file to start from.
    pub zenoh_config: Option<PathBuf>,
    /// Credentials; `None`: no authentication, no access control.
    pub credentials: Option<Credentials>,
}

fn acl(role: Role, keys: &Keys) -> Value {
    let down = format!("{}/down/**", keys.prefix);
    let up = format!("{}/up/**", keys.prefix);
    let rule = |id: &str, msgs: &[&str], flows: &[&str], key: &str| json!({"id": id, "messages": msgs, "flows": flows, "permission": "allow", "key_exprs": [key]});
    let subs = ["declare_subscriber"];
    let both = ["ingress", "egress"];
    let rules = vec![
        rule("put_down_in", &["put"], &["ingress"], &down),
        rule("put_down_out", &["put"], &["egress"], &down),
        rule("put_up_in", &["put"], &["ingress"], &up),
        rule("put_up_out", &["put"], &["egress"], &up),
        rule("sub_down", &subs, &both, &down),
        rule("sub_up", &subs, &both, &up),
    ];
    // Which rules apply to traffic with which peer, seen from this node.
    let policies = match role {
        Role::Loop => json!([
            {"rules": ["put_down_in", "sub_down", "sub_up"], "subjects": ["sequence"]},
            {"rules": ["put_up_out", "sub_up"], "subjects": ["sequence", "monitor"]},
        ]),
        Role::Sequence => json!([
            {"rules": ["put_up_in", "sub_up", "sub_down"], "subjects": ["loop"]},
            {"rules": ["put_down_out", "sub_down"], "subjects": ["loop", "monitor"]},
        ]),
        Role::Monitor => json!([
            {"rules": ["put_up_in", "sub_up"], "subjects": ["loop"]},
            {"rules": ["put_down_in", "sub_down"], "subjects": ["sequence"]},
        ]),
    };
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [
            {"id": "sequence", "usernames": ["sequence"]},
            {"id": "loop", "usernames": ["loop"]},
            {"id": "monitor", "usernames": ["monitor"]},
        ],
        "policies": policies,
    })
}

/// The Zenoh configuration of a node, as JSON (what [`open`] feeds to Zenoh).
pub fn config_json(role: Role, keys: &Keys, net: &NetOptions) -> Value {
    let (own, other) = match role {
        Role::Loop => (DEFAULT_LOOP_ENDPOINT, DEFAULT_SEQUENCE_ENDPOINT),
        Role::Sequence => (DEFAULT_SEQUENCE_ENDPOINT, DEFAULT_LOOP_ENDPOINT),
        Role::Monitor => ("tcp/127.0.0.1:0", DEFAULT_LOOP_ENDPOINT),
    };
    let listen = if net.listen.is_empty() {
        vec![own.to_string()]
    } else {
        net.listen.clone()
    };
    let connect = if net.connect.is_empty() {
        vec![other.to_string()]
    } else {
        net.connect.clone()
    };
    let mut c = json!({
        "mode": "peer",
        "listen": {"endpoints": listen},
        "connect": {
            "endpoints": connect,
            "retry": {"period_init_ms": 20, "period_max_ms": 200, "period_increase_factor": 1.5},
        },
        "scouting": {"multicast": {"enabled": false}},
    });
    if let Some(cr) = &net.credentials {
        c["transport"] = json!({"auth": {"usrpwd": {
            "user": cr.user,
            "password": cr.password,
            "dictionary_file": cr.users_file.display().to_string(),
        }}});
        c["access_control"] = acl(role, keys);
    }
    c
}

/// Open a Zenoh session for `role`. Without a configuration file the session is configured
/// entirely by [`config_json`]; with one, the file is the base and only what was given
/// explicitly (endpoints, credentials with their access control) is set on top.
pub fn open(role: Role, keys: &Keys, net: &NetOptions) -> Result<zenoh::Session> {
    use zenoh::Wait;
    let ours = config_json(role, keys, net);
    let cfg = match &net.zenoh_config {
        None => zenoh::Config::from_json5(&ours.to_string())
            .map_err(|e| NetError::zenoh("configuration", e))?,
        Some(p) => {
            let mut cfg =
                zenoh::Config::from_file(p).map_err(|e| NetError::zenoh("config file", e))?;
            let mut set = |path: &str, v: &Value| {
                cfg.insert_json5(path, &v.to_string())
                    .map_err(|e| NetError::zenoh("configuration", e))
            };
            if !net.listen.is_empty() {
                set("listen/endpoints", &ours["listen"]["endpoints"])?;
            }
            if !net.connect.is_empty() {
                set("connect/endpoints", &ours["connect"]["endpoints"])?;
            }
            if net.credentials.is_some() {
                set(
                    "transport/auth/usrpwd",
                    &ours["transport"]["auth"]["usrpwd"],
                )?;
                set("access_control", &ours["access_control"])?;
            }
            cfg
        }
    };
    zenoh::open(cfg)
        .wait()
        .map_err(|e| NetError::zenoh("open session", e))
}

/// Read a password file (first line, trimmed).
pub fn read_password(path: &std::path::Path) -> Result<String> {
    let s = std::fs::read_to_string(path).map_err(|e| NetError::io(path, e))?;
    let p = s.lines().next().unwrap_or("").trim().to_string();
    if p.is_empty() {
        return Err(NetError::InvalidOption {
            name: "password-file",
            value: path.display().to_string(),
            expected: "a file whose first line is the password",
        });
    }
    Ok(p)
}

/// A random hex secret of 32 characters from the OS (`/dev/urandom`).
pub fn random_secret() -> Result<String> {
    use std::io::Read;
    let mut b = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut b))
        .map_err(|e| NetError::io("/dev/urandom", e))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Nanoseconds since the UNIX epoch (session ids grow across restarts of a node).
pub fn unix_nanos() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(1)
        .max(1)
}
