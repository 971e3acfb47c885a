//! Opening a zenoh session in one of the fleet's roles.

use zenoh::{Config, Session, Wait};

use crate::security::Security;

/// How a process joins the bus: the fleet is a star around the master's router.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Role {
    /// The hub every other process connects to: the master, a zenoh router. It
    /// enforces the access control `acl` (zenoh's `access_control` section, JSON5)
    /// on every link but its own.
    Router {
        /// Endpoints, e.g. `tls/127.0.0.1:7447`.
        listen: Vec<String>,
        /// The access control section, when the fleet has one.
        acl: Option<String>,
    },
    /// A client of the router: an agent, the operator, the supervisor. Clients, not
    /// peers: peers that reach each other bypass the router's access control.
    Client {
        /// Endpoints to connect to (the router, or the link the launcher puts in
        /// between to cut it on purpose).
        connect: Vec<String>,
    },
}

/// A session could not be opened.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BusError {
    /// The configuration was refused.
    #[error("zenoh configuration: {0}")]
    Config(String),
    /// The session did not open (a listen failed, no peer reachable, ...).
    #[error("cannot open the zenoh session ({role}): {reason}")]
    Open {
        /// Which role.
        role: String,
        /// zenoh's reason.
        reason: String,
    },
    /// A publication or a declaration failed.
    #[error("{what}: {reason}")]
    Io {
        /// What was done.
        what: String,
        /// zenoh's reason.
        reason: String,
    },
}

fn list(v: &[String]) -> String {
    format!(
        "[{}]",
        v.iter()
            .map(|e| format!("{e:?}"))
            .collect::<Vec<_>>()
            .join(",")
    )
}

/// The zenoh configuration of a role, secured by `security`. `lease_ms` is the link
/// lease ([`LEASE_MS`] for the fleet).
pub fn config(role: &Role, security: &Security, lease_ms: u64) -> Result<Config, BusError> {
    let scheme = crate::security::scheme(security);
    let endpoints = match role {
        Role::Router { listen, .. } => listen,
        Role::Client { connect } => connect,
    };
    if let Some(e) = endpoints
        .iter()
        .find(|e| !e.starts_with(&format!("{scheme}/")))
    {
        return Err(BusError::Config(format!(
            "endpoint {e:?} is not a {scheme}/ endpoint, and the bus is {}",
            match security {
                Security::Insecure => "insecure (plain TCP)",
                Security::Tls(_) => "secured with mutual TLS",
            }
        )));
    }
    let mut c = Config::default();
    let mut set = |k: &str, v: &str| {
        c.insert_json5(k, v)
            .map_err(|e| BusError::Config(format!("{k} = {v}: {e}")))
    };
    let (mode, listen, connect): (&str, Vec<String>, Vec<String>) = match role {
        Role::Router { listen, .. } => ("router", listen.clone(), vec![]),
        Role::Client { connect } => ("client", vec![], connect.clone()),
    };
    set("mode", &format!("{mode:?}"))?;
    set("scouting/multicast/enabled", "false")?;
    set("scouting/delay", "0")?;
    // A star, not a mesh: every process links to the hub (or router) only, so the
    // master sees each robot's one link, and cutting it cuts the robot off.
    set("scouting/gossip/enabled", "false")?;
    set("listen/endpoints", &list(&listen))?;
    set("connect/endpoints", &list(&connect))?;
    set(
        "connect/retry",
        "{ period_init_ms: 50, period_max_ms: 500, period_increase_factor: 2 }",
    )?;
    set("transport/link/tx/lease", &lease_ms.to_string())?;
    set("transport/link/tx/keep_alive", "4")?;
    set("queries_default_timeout", "3000")?;
    // No peer makes this process hold more than one fleet program's worth of one
    // message (zenoh's default is 1 GiB, reassembled before any decoder sees it).
    set(
        "transport/link/rx/max_message_size",
        &MAX_MESSAGE_BYTES.to_string(),
    )?;
    for (k, v) in crate::security::settings(security, matches!(role, Role::Router { .. })) {
        set(&k, &v)?;
    }
    if let Role::Router { acl: Some(acl), .. } = role {
        set("access_control", acl)?;
    }
    Ok(c)
}

/// How long a client keeps trying to reach the router when it opens its session
/// (an agent may start before the master listens).
pub const CLIENT_CONNECT_WITHIN: std::time::Duration = std::time::Duration::from_secs(30);

/// Opens a session in `role`, secured by `security`; a client tries to reach the
/// router for [`CLIENT_CONNECT_WITHIN`].
pub fn open(role: &Role, security: &Security) -> Result<Session, BusError> {
    open_within(role, security, CLIENT_CONNECT_WITHIN)
}

/// Opens a session in `role`, secured by `security`; a client tries to reach the
/// router for `within`, then fails saying so.
pub fn open_within(
    role: &Role,
    security: &Security,
    within: std::time::Duration,
) -> Result<Session, BusError> {
    if let Security::Tls(f) = security {
        f.check(None, None)
            .map_err(|e| BusError::Config(e.to_string()))?;
    }
    let mut cfg = config(role, security, LEASE_MS)?;
    if matches!(role, Role::Client { .. }) {
        cfg.insert_json5("connect/timeout_ms", &within.as_millis().to_string())
            .map_err(|e| BusError::Config(format!("connect/timeout_ms: {e}")))?;
    }
    zenoh::open(cfg).wait().map_err(|e| BusError::Open {
        role: format!("{role:?}"),
        reason: e.to_string(),
    })
}

/// The longest message zenoh reassembles for this process, bytes: the largest
/// payload of the protocol (a fleet program, fetched from the master) and its
/// envelope.
pub const MAX_MESSAGE_BYTES: usize = manyhands_shared::codec::limit::PROGRAM + (1 << 20);

/// The fleet's link lease, ms: a frozen peer's liveliness token goes after about this.
pub const LEASE_MS: u64 = 2000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_role_makes_a_valid_configuration() {
        let tls = Security::Tls(crate::security::TlsFiles {
            ca: "ca.pem".into(),
            cert: "c.pem".into(),
            key: "c.key".into(),
        });
        for (role, sec) in [
            (
                Role::Router {
                    listen: vec!["tcp/127.0.0.1:17447".into()],
                    acl: None,
                },
                Security::Insecure,
            ),
            (
                Role::Client {
                    connect: vec!["tls/127.0.0.1:17447".into()],
                },
                tls.clone(),
            ),
            (
                Role::Router {
                    listen: vec!["tls/10.9.0.1:7447".into()],
                    acl: Some(r#"{ enabled: true, default_permission: "deny", rules: [], subjects: [], policies: [] }"#.into()),
                },
                tls.clone(),
            ),
        ] {
            config(&role, &sec, LEASE_MS).unwrap_or_else(|e| panic!("{role:?}: {e}"));
        }
    }

    #[test]
    fn an_endpoint_of_the_wrong_scheme_is_refused() {
        let e = config(
            &Role::Client {
                connect: vec!["tcp/127.0.0.1:1".into()],
            },
            &Security::Tls(crate::security::TlsFiles {
                ca: "a".into(),
                cert: "b".into(),
                key: "c".into(),
            }),
            LEASE_MS,
        )
        .expect_err("tcp under TLS");
        assert!(e.to_string().contains("not a tls/ endpoint"), "{e}");
    }
}
