//! The fleet launcher: `fleet run TASK` and `fleet up MANIFEST` take a paper task, a
//! demonstration directory or a compiled program through the teacher, start the
//! world, the master and one agent per robot as processes, supervise them until the
//! run ends, and write the run directory (docs/formats.md §12).
//!
//! Layout, from what a run is made of to the command line:
//! - [`manifest`]: the manifest — what to run, hosts, placement, restart policies,
//!   faults — parsed and checked before anything starts;
//! - [`paper`]: demonstrations for a fleet (a paper task synthesised, or a
//!   directory) through the teacher's pipeline;
//! - [`procs`]: child processes with their logs, in their own process groups,
//!   killed on drop;
//! - [`proxy`]: each robot's cuttable link to the master (`fleet partition`);
//! - [`pki`]: the fleet's certificate authority and one certificate per process;
//! - [`argv`]: every process's command line, for the supervisor and for systemd;
//! - [`supervisor`]: launch checks, restarts, fault injection on the robot's
//!   clock, the control socket, CPU and memory per process;
//! - [`export`]: `fleet export systemd`, the fleet as systemd units per host;
//! - [`run`]: one run from manifest to `result.json` (prepare, supervise, stop);
//! - [`result`]: the outcome read back from the master's journal;
//! - [`cleanup`]: what a run whose launcher died left behind, found and removed;
//! - [`operator`]: an operator's zenoh session to a running master (`fleet status`);
//! - [`inproc`]: a program against the world inside this process (`fleet sim`);
//! - [`timeline`]: the merged trace, the picture and who waited for whom;
//! - [`bench`](mod@bench): the benchmark suite and its peers;
//! - [`progress`]: progress on a terminal (a bar or a spinner), plain lines elsewhere;
//! - [`cli`]: the `fleet` command line, one file per command family.

pub mod argv;
pub mod bench;
pub mod cleanup;
pub mod cli;
pub mod export;
pub mod inproc;
pub mod manifest;
pub mod operator;
pub mod paper;
pub mod pki;
pub mod procs;
pub mod progress;
pub mod proxy;
pub mod result;
pub mod run;
pub mod supervisor;
pub mod timeline;
