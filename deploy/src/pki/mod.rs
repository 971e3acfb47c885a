//! The fleet's public-key infrastructure: a certificate authority per fleet and one
//! certificate per process — `master` (valid for the addresses it listens on), one
//! `agent-<robot>` per robot, `operator` (status clients: `fleet status`, the
//! studio) and `supervisor` (the launcher, which watches decisions for its fault
//! triggers) — made at start into the run directory's `pki/` (private keys mode
//! 0600), or taken from a directory the manifest names (a site's own CA); and the
//! access control the master's router enforces, generated from the program and the
//! manifest.
//!
//! - [`make`]: making and checking the certificates (`fleet pki make/show`);
//! - [`acl`]: the router's access control, default deny.
//!
//! The world speaks no zenoh (it serves the robots' basic nodes over iceoryx2
//! shared memory): it has no certificate and no rights on the bus.

pub mod acl;
pub mod make;

pub use acl::{access_control, access_control_for};
pub use make::{Identity, check_dir, identities, make_dir, robots_in, show_dir};

/// The file name of a process's certificate and key in a pki directory.
pub const MASTER: &str = "master";
/// The operator's identity.
pub const OPERATOR: &str = "operator";
/// The launcher's identity.
pub const SUPERVISOR: &str = "supervisor";
