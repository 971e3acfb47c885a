//! The operator's view of a running fleet over the bus: a zenoh client session to
//! its master (the endpoint `fleet.json` names), with the operator's certificate
//! when the bus is secured, and the master's status answer.
//! `fleet status`, `fleet watch` and the studio use this, and nothing else opens an
//! operator's session.

use std::time::Duration;

use anyhow::{Context, Result};
use serde_json::Value;

use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{Role, Security, TlsFiles};
use manyhands_shared::keys::FleetKeys;

/// Whether `e` (from [`Operator::connect`]) says the operator's identity files are
/// wrong, rather than the master unreachable: waiting will not mend it.
pub fn is_identity_error(e: &anyhow::Error) -> bool {
    matches!(
        e.downcast_ref::<manyhands_fleet_bus::BusError>(),
        Some(manyhands_fleet_bus::BusError::Config(_))
    )
}

/// A session to a fleet's master, as its operator.
pub struct Operator {
    session: Session,
    keys: FleetKeys,
}

impl std::fmt::Debug for Operator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Operator")
            .field("fleet", &self.keys.fleet())
            .finish_non_exhaustive()
    }
}

impl Operator {
    /// Connects to the master of the fleet the supervisor's state `fleet` describes
    /// (its `run` and `endpoint`: `fleet.json`, or `fleet status`'s answer).
    pub fn connect(fleet: &Value) -> Result<Operator> {
        let endpoint = fleet["endpoint"]
            .as_str()
            .context("the fleet's state names no master endpoint")?;
        let run = fleet["run"]
            .as_str()
            .context("the fleet's state names no run")?;
        let security = match fleet["security"]["mode"].as_str() {
            Some("none") => Security::Insecure,
            _ => {
                let op = &fleet["security"]["operator"];
                let path = |k: &str| -> Result<std::path::PathBuf> {
                    op[k]
                        .as_str()
                        .map(std::path::PathBuf::from)
                        .with_context(|| format!("the fleet's state names no operator {k} file"))
                };
                Security::Tls(TlsFiles {
                    ca: path("ca")?,
                    cert: path("cert")?,
                    key: path("key")?,
                })
            }
        };
        let session = manyhands_fleet_bus::open_within(
            &Role::Client {
                connect: vec![endpoint.to_string()],
            },
            &security,
            Duration::from_secs(5),
        )?;
        Ok(Operator {
            session,
            keys: FleetKeys::new(run),
        })
    }

    /// The master's status, or None when it does not answer within `within`.
    pub fn status(&self, within: Duration) -> Option<Value> {
        let replies = self
            .session
            .get(self.keys.status())
            .timeout(within)
            .wait()
            .ok()?;
        let reply = replies.recv().ok()?;
        serde_json::from_slice(&reply.result().ok()?.payload().to_bytes()).ok()
    }

    /// Closes the session.
    pub fn close(self) {
        let _ = self.session.close().wait();
    }
}
