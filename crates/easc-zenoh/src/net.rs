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
//! | `P/events` | sequence → monitors | the detector's events as they are raised (JSON) |
//! | `P/status/loop`, `P/status/sequence` | queryables | each node's status (JSON, [`crate::status`]) |
//! | `P/alive/loop`, `P/alive/sequence` | liveliness tokens | present while the node runs |
//!
//! Wire messages are put with the encoding `application/octet-stream;easc.wire.<kind>.v3`
//! ([`down_encoding`], [`up_encoding`]), JSON with `application/json`.
//!
//! # Endpoints
//!
//! With no configuration both nodes run in peer mode on loopback: the loop listens on
//! `tcp/127.0.0.1:7450` and the sequence connects to it (either may start first: the
//! connection is retried); without credentials the sequence also listens on
//! `tcp/127.0.0.1:7451` for monitors. Multicast scouting and gossip are off. `--listen`,
//! `--connect` or a Zenoh configuration file (`--zenoh-config`, or `deployment.config_file`
//! in the model) replace these for several machines.
//!
//! # Security
//!
//! With credentials (`--user`, `--password-file`, `--users-file`) a node authenticates with
//! Zenoh's user/password scheme and accepts only peers listed in the users file, and the loop
//! node enables Zenoh access control with default *deny* (see [`acl`]): only user `sequence`
//! may put on `P/down/**`; `sequence` and `monitor` may subscribe to `P/up/**`. Without
//! credentials every endpoint must be loopback ([`check_exposure`]) unless `--insecure` is
//! given. The threat model of each mode is in `docs/distributed.md`.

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
    /// `prefix/events`: the detector's events (JSON).
    pub events: String,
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
            events: format!("{p}/events"),
        })
    }

    /// `prefix/alive/<role>`: the liveliness token of a node.
    pub fn alive(&self, role: Role) -> String {
        format!("{}/alive/{}", self.prefix, role.user())
    }

    /// `prefix/status/<role>`: the status queryable of a node.
    pub fn status(&self, role: Role) -> String {
        format!("{}/status/{}", self.prefix, role.user())
    }
}

/// The encoding of a wire message of `kind` (`down` or `up`): `application/octet-stream` with
/// the schema `easc.wire.<kind>.v<WIRE_VERSION>`.
fn wire_encoding(kind: &str) -> zenoh::bytes::Encoding {
    zenoh::bytes::Encoding::APPLICATION_OCTET_STREAM
        .with_schema(format!("easc.wire.{kind}.v{}", easc_wire::WIRE_VERSION))
}

/// The encoding of `P/down/setpoint` samples: `application/octet-stream;easc.wire.down.v3`.
pub fn down_encoding() -> zenoh::bytes::Encoding {
    wire_encoding("down")
}

/// The encoding of `P/up/state` samples: `application/octet-stream;easc.wire.up.v3`.
pub fn up_encoding() -> zenoh::bytes::Encoding {
    wire_encoding("up")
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
    /// Enable the access-control rules (default; off only to diagnose a deployment).
    pub acl: bool,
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
    /// Zenoh's low-latency transport (no priorities/batching pipeline). Every peer of the
    /// deployment, monitors included, must set it too, or the link is refused.
    pub low_latency: bool,
    /// Allow an endpoint that is not loopback without credentials (refused otherwise).
    pub insecure: bool,
}

/// An endpoint on this machine only: `tcp/127.x.x.x:…`, `tcp/[::1]:…` or `tcp/localhost:…`
/// (`0.0.0.0` and `[::]` listen on every interface: not loopback).
pub fn is_loopback(endpoint: &str) -> bool {
    let addr = endpoint.split_once('/').map_or(endpoint, |(_, a)| a);
    let addr = addr.split('#').next().unwrap_or(addr);
    let host = match addr.rsplit_once(':') {
        Some((h, _)) => h,
        None => addr,
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

/// Authenticated mode is the default off loopback: without credentials, every endpoint must be
/// loopback unless `insecure` is set. The error names the endpoint and the remedies.
pub fn check_exposure(endpoints: &[String], net: &NetOptions) -> Result<()> {
    if net.credentials.is_some() || net.insecure {
        return Ok(());
    }
    match endpoints.iter().find(|e| !is_loopback(e)) {
        None => Ok(()),
        Some(e) => Err(NetError::InvalidOption {
            name: "endpoint",
            value: e.clone(),
            expected: "a loopback endpoint (tcp/127.0.0.1:PORT) without credentials; off \
                       loopback, authenticate with --user/--password-file/--users-file \
                       (launch: --secure), or accept unauthenticated peers with --insecure",
        }),
    }
}

/// Access control of the loop node (default deny), by authenticated user name:
/// `sequence` may put setpoints (`P/down/**`) and subscribe to the state; `monitor` may
/// subscribe to the state; nobody else may do anything, and nobody may put state but this node.
/// For monitoring: `sequence` may declare its liveliness token and status queryable and put
/// events; `monitor` may watch the tokens, query the status and subscribe to the events (it may
/// declare no token, queryable or event of its own).
pub fn acl(keys: &Keys) -> Value {
    let down = format!("{}/down/**", keys.prefix);
    let up = format!("{}/up/**", keys.prefix);
    let alive = format!("{}/alive/**", keys.prefix);
    let status = format!("{}/status/**", keys.prefix);
    let events = keys.events.clone();
    let rule = |id: &str, msgs: &[&str], flows: &[&str], key: &str| json!({"id": id, "messages": msgs, "flows": flows, "permission": "allow", "key_exprs": [key]});
    let both = ["ingress", "egress"];
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": [
            rule("setpoints_in", &["put"], &["ingress"], &down),
            rule("setpoint_subscription", &["declare_subscriber"], &both, &down),
            rule("state_out", &["put"], &["egress"], &up),
            rule("state_subscription", &["declare_subscriber"], &both, &up),
            rule("token_in", &["liveliness_token"], &["ingress"], &alive),
            rule("token_out", &["liveliness_token"], &["egress"], &alive),
            rule("token_watch", &["declare_liveliness_subscriber", "liveliness_query"], &both, &alive),
            rule("status_queryable_in", &["declare_queryable"], &["ingress"], &status),
            rule("status_queryable_out", &["declare_queryable"], &["egress"], &status),
            rule("status_query", &["query"], &both, &status),
            rule("status_reply_in", &["reply"], &["ingress"], &status),
            rule("status_reply_out", &["reply"], &["egress"], &status),
            rule("events_in", &["put"], &["ingress"], &events),
            rule("events_out", &["put"], &["egress"], &events),
            rule("events_subscription", &["declare_subscriber"], &both, &events),
        ],
        "subjects": [
            {"id": "sequence", "usernames": ["sequence"]},
            {"id": "monitor", "usernames": ["monitor"]},
        ],
        "policies": [
            {"rules": ["setpoints_in", "setpoint_subscription"], "subjects": ["sequence"]},
            {"rules": ["state_out", "state_subscription"], "subjects": ["sequence", "monitor"]},
            {"rules": ["token_in", "status_queryable_in", "status_reply_in", "events_in"], "subjects": ["sequence"]},
            {"rules": ["token_out", "token_watch", "status_queryable_out", "status_query",
                       "status_reply_out", "events_out", "events_subscription"],
             "subjects": ["sequence", "monitor"]},
        ],
    })
}

/// The Zenoh configuration of a node, as JSON (what [`open`] feeds to Zenoh).
///
/// Topology: the loop node listens (default [`DEFAULT_LOOP_ENDPOINT`]) and connects nowhere;
/// the sequence node and monitors connect to it. Without credentials the sequence node also
/// listens ([`DEFAULT_SEQUENCE_ENDPOINT`]) so a monitor can read the setpoints there; with
/// credentials it listens nowhere, so its only link is the authenticated one it opened. Gossip and
/// multicast scouting are off: a node talks exactly to the endpoints configured.
///
/// Zenoh's user/password scheme authenticates the connecting side to the listening side, so
/// the access-control rules are enforced by the listener: the loop node, which owns the tank.
pub fn config_json(role: Role, keys: &Keys, net: &NetOptions) -> Value {
    let secure = net.credentials.is_some();
    let or = |given: &Vec<String>, default: &[&str]| -> Vec<String> {
        if given.is_empty() {
            default.iter().map(|s| s.to_string()).collect()
        } else {
            given.clone()
        }
    };
    let (listen, connect) = match role {
        Role::Loop => (
            or(&net.listen, &[DEFAULT_LOOP_ENDPOINT]),
            net.connect.clone(),
        ),
        Role::Sequence => (
            or(
                &net.listen,
                if secure {
                    &[]
                } else {
                    &[DEFAULT_SEQUENCE_ENDPOINT]
                },
            ),
            or(&net.connect, &[DEFAULT_LOOP_ENDPOINT]),
        ),
        Role::Monitor => (
            net.listen.clone(),
            or(&net.connect, &[DEFAULT_LOOP_ENDPOINT]),
        ),
    };
    let mut c = json!({
        "mode": "peer",
        "listen": {"endpoints": listen},
        "connect": {
            "endpoints": connect,
            "retry": {"period_init_ms": 20, "period_max_ms": 200, "period_increase_factor": 1.5},
        },
        "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
    });
    if net.low_latency {
        c["transport"] = json!({"unicast": {"lowlatency": true, "qos": {"enabled": false}}});
    }
    if let Some(cr) = &net.credentials {
        if c.get("transport").is_none() {
            c["transport"] = json!({});
        }
        c["transport"]["auth"] = json!({"usrpwd": {
            "user": cr.user,
            "password": cr.password,
            "dictionary_file": cr.users_file.display().to_string(),
        }});
        if cr.acl && role == Role::Loop {
            c["access_control"] = acl(keys);
        }
    }
    c
}

/// The endpoints `role` listens on under `net` (before a configuration file's own).
pub fn listen_endpoints(role: Role, net: &NetOptions) -> Vec<String> {
    endpoints_of(&config_json(role, &Keys::new("easc/x").expect("valid"), net)["listen"])
}

/// The endpoints `role` connects to under `net` (before a configuration file's own).
pub fn connect_endpoints(role: Role, net: &NetOptions) -> Vec<String> {
    let c = config_json(role, &Keys::new("easc/x").expect("valid"), net);
    endpoints_of(&c["connect"]["endpoints"])
}

/// Every endpoint string under a JSON value (a list, or Zenoh's per-mode object of lists).
fn endpoints_of(v: &Value) -> Vec<String> {
    match v {
        Value::String(s) => vec![s.clone()],
        Value::Array(a) => a.iter().flat_map(endpoints_of).collect(),
        Value::Object(o) => o
            .iter()
            .filter(|(k, _)| k.as_str() != "retry")
            .flat_map(|(_, v)| endpoints_of(v))
            .collect(),
        _ => vec![],
    }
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
            if !p.is_file() {
                return Err(NetError::io(
                    p,
                    std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "Zenoh configuration file not found (--zenoh-config, or deployment.config of the model)",
                    ),
                ));
            }
            let mut cfg = zenoh::Config::from_file(p).map_err(|e| NetError::Zenoh {
                what: "config file",
                message: format!("{}: {e}", p.display()),
            })?;
            let set = |cfg: &mut zenoh::Config, path: &str, v: &Value| {
                cfg.insert_json5(path, &v.to_string())
                    .map_err(|e| NetError::zenoh("configuration", e))
            };
            // endpoints: the ones given, else the role's defaults unless the file sets its own
            let default = zenoh::Config::default();
            for key in ["listen/endpoints", "connect/endpoints"] {
                let given = if key.starts_with("listen") {
                    &net.listen
                } else {
                    &net.connect
                };
                let unset = cfg.get_json(key).ok() == default.get_json(key).ok();
                if !given.is_empty() || unset {
                    let v = if key.starts_with("listen") {
                        &ours["listen"]["endpoints"]
                    } else {
                        &ours["connect"]["endpoints"]
                    };
                    set(&mut cfg, key, v)?;
                }
            }
            if net.credentials.is_some() {
                set(
                    &mut cfg,
                    "transport/auth/usrpwd",
                    &ours["transport"]["auth"]["usrpwd"],
                )?;
                if ours.get("access_control").is_some() {
                    set(&mut cfg, "access_control", &ours["access_control"])?;
                }
            }
            cfg
        }
    };
    let mut endpoints = Vec::new();
    for key in ["listen/endpoints", "connect/endpoints"] {
        if let Some(v) = cfg
            .get_json(key)
            .ok()
            .and_then(|s| serde_json::from_str::<Value>(&s).ok())
        {
            endpoints.extend(endpoints_of(&v));
        }
    }
    check_exposure(&endpoints, net)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configurations_are_accepted_by_zenoh() {
        let keys = Keys::new("easc/cart").unwrap();
        let dir = std::env::temp_dir();
        for role in [Role::Sequence, Role::Loop, Role::Monitor] {
            for credentials in [
                None,
                Some(Credentials {
                    user: role.user().into(),
                    password: "pw".into(),
                    users_file: dir.join("users.txt"),
                    acl: true,
                }),
            ] {
                let secure = credentials.is_some();
                let net = NetOptions {
                    credentials,
                    ..Default::default()
                };
                let c = config_json(role, &keys, &net);
                zenoh::Config::from_json5(&c.to_string())
                    .unwrap_or_else(|e| panic!("{role:?} secure={secure}: {e}\n{c}"));
                assert_eq!(
                    c.get("access_control").is_some(),
                    secure && role == Role::Loop
                );
                let listens = !c["listen"]["endpoints"].as_array().unwrap().is_empty();
                assert_eq!(
                    listens,
                    role == Role::Loop || (role == Role::Sequence && !secure)
                );
            }
        }
    }

    #[test]
    fn unauthenticated_endpoints_off_loopback_are_refused() {
        for e in [
            "tcp/127.0.0.1:7450",
            "tcp/127.8.9.1:1",
            "tcp/[::1]:7450",
            "tcp/localhost:7450",
        ] {
            assert!(is_loopback(e), "{e}");
        }
        for e in [
            "tcp/0.0.0.0:7450",
            "tcp/[::]:7450",
            "tcp/10.0.0.2:7450",
            "tcp/robot.local:7450",
        ] {
            assert!(!is_loopback(e), "{e}");
        }
        let open = NetOptions::default();
        let off = [
            "tcp/127.0.0.1:1".to_string(),
            "tcp/10.0.0.2:7450".to_string(),
        ];
        let e = check_exposure(&off, &open).unwrap_err();
        assert!(e.to_string().contains("tcp/10.0.0.2:7450"), "{e}");
        assert!(check_exposure(&off[..1], &open).is_ok());
        let insecure = NetOptions {
            insecure: true,
            ..Default::default()
        };
        assert!(check_exposure(&off, &insecure).is_ok());
        let secure = NetOptions {
            credentials: Some(Credentials {
                user: "loop".into(),
                password: "pw".into(),
                users_file: "users.txt".into(),
                acl: true,
            }),
            ..Default::default()
        };
        assert!(check_exposure(&off, &secure).is_ok());
    }

    #[test]
    fn a_monitor_may_watch_and_query_but_declare_nothing() {
        let keys = Keys::new("easc/cart").unwrap();
        let a = acl(&keys);
        let rules: std::collections::HashMap<&str, &Value> = a["rules"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| (r["id"].as_str().unwrap(), r))
            .collect();
        let granted = |subject: &str| -> Vec<(String, String, String)> {
            let mut g = vec![];
            for p in a["policies"].as_array().unwrap() {
                if !p["subjects"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|s| s == subject)
                {
                    continue;
                }
                for id in p["rules"].as_array().unwrap() {
                    let r = rules[id.as_str().unwrap()];
                    for m in r["messages"].as_array().unwrap() {
                        for f in r["flows"].as_array().unwrap() {
                            let key = r["key_exprs"][0].as_str().unwrap().to_string();
                            g.push((m.as_str().unwrap().into(), f.as_str().unwrap().into(), key));
                        }
                    }
                }
            }
            g
        };
        let monitor = granted("monitor");
        // nothing the monitor sends in may declare or put anything but subscriptions, queries
        // and liveliness watches
        for (m, f, key) in &monitor {
            if f == "ingress" {
                assert!(
                    [
                        "declare_subscriber",
                        "query",
                        "declare_liveliness_subscriber",
                        "liveliness_query"
                    ]
                    .contains(&m.as_str()),
                    "monitor may send {m} on {key}"
                );
            }
        }
        let has = |g: &[(String, String, String)], m: &str, f: &str, key: &str| {
            g.iter()
                .any(|x| (x.0.as_str(), x.1.as_str(), x.2.as_str()) == (m, f, key))
        };
        assert!(has(&monitor, "query", "ingress", "easc/cart/status/**"));
        assert!(has(&monitor, "reply", "egress", "easc/cart/status/**"));
        assert!(has(
            &monitor,
            "liveliness_token",
            "egress",
            "easc/cart/alive/**"
        ));
        assert!(has(&monitor, "put", "egress", "easc/cart/up/**"));
        let sequence = granted("sequence");
        assert!(has(
            &sequence,
            "liveliness_token",
            "ingress",
            "easc/cart/alive/**"
        ));
        assert!(has(&sequence, "put", "ingress", "easc/cart/events"));
        assert!(!has(&sequence, "put", "ingress", "easc/cart/up/**"));
    }

    #[test]
    fn key_prefixes() {
        let k = Keys::new("easc/cart1/").unwrap();
        assert_eq!(k.down, "easc/cart1/down/setpoint");
        assert_eq!(k.up, "easc/cart1/up/state");
        assert_eq!(k.events, "easc/cart1/events");
        assert_eq!(k.alive(Role::Loop), "easc/cart1/alive/loop");
        assert_eq!(k.status(Role::Sequence), "easc/cart1/status/sequence");
        assert_eq!(
            up_encoding().to_string(),
            "application/octet-stream;easc.wire.up.v3"
        );
        assert_eq!(
            down_encoding().to_string(),
            "application/octet-stream;easc.wire.down.v3"
        );
        for bad in ["", "easc/*", "/easc", "a b"] {
            assert_eq!(Keys::new(bad).unwrap_err().kind(), "invalid_option");
        }
    }
}
