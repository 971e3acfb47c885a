//! Hostile and careless peers change nothing and stall nobody.
//!
//! A red-team pass on the secured bus found two ways to stop a fleet without any
//! forgery the access control could catch:
//! - a 45-byte report on an agent's own key, with its own certificate, whose
//!   robot name announced 2^40 bytes, aborted the master (the decoder allocated
//!   before it read); three of them used up its restarts;
//! - about twenty junk TCP connections a second to the master's TLS port, from
//!   anyone, stalled the TLS link's accept loop (it slept 100 ms after each failed
//!   handshake): a restarted agent never got back in, and `fleet status` could
//!   not connect.
//!
//! Both run here against a real secured fleet: the messages are counted and the
//! master's process is the same one at the end; the flood comes from this test
//! (loopback, bounded in count and time) while an agent is killed and restarted.

use std::io::Write;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use serde_json::Value;

use manyhands_shared::program::ProgramHash;
use manyhands_shared::protocol::{Kind, PROTOCOL_VERSION};
use manyhands_tests::secured::{Fleet, hex, refused_on, start};
use manyhands_tests::{fleet, fleet_lock, read_json, wait_for};

/// A message of `kind` for program `hash` whose first string announces 2^40 bytes.
fn terabyte_bomb(kind: Kind, hash: ProgramHash) -> Vec<u8> {
    let mut b = vec![b'M', b'H', kind as u8, PROTOCOL_VERSION];
    b.extend_from_slice(&hash.0);
    b.push(253); // bincode's varint marker for a u64 that follows
    b.extend_from_slice(&(1u64 << 40).to_le_bytes());
    b
}

/// The master's pid and restarts, as the launcher's state says.
fn master_process(f: &Fleet) -> (i64, i64) {
    let s = read_json(&f.out.join("fleet.json"));
    let m = s["processes"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == "master"))
        .cloned()
        .expect("the master in fleet.json");
    (
        m["pid"].as_i64().expect("pid"),
        m["restarts"].as_i64().expect("restarts"),
    )
}

#[test]
fn messages_announcing_a_terabyte_or_over_their_limit_are_counted_and_change_nothing() {
    let _guard = fleet_lock();
    let mut f = start("task3", "bomb", "2", &[]);
    let running = f.running();
    let hash = ProgramHash::from_hex(running["program"].as_str().expect("hash")).expect("hex");
    let before = master_process(&f);
    let report = terabyte_bomb(Kind::Report, hash);
    assert_eq!(report.len(), 45, "the message the red team sent");
    let long = [b'M', b'H', Kind::Report as u8, PROTOCOL_VERSION];
    let lines = f.client(serde_json::json!([
        f.open(Some("agent-lift-1")),
        {"put": {"key": f.key("report/lift-1"), "hex": hex(&report)}},
        {"put": {"key": f.key("report/lift-1"), "hex": hex(&report)}},
        {"put": {"key": f.key("report/lift-1"), "hex": hex(&report)}},
        {"put": {"key": f.key("heartbeat/lift-1"), "hex": hex(&terabyte_bomb(Kind::Heartbeat, hash))}},
        {"put": {"key": f.key("report/lift-1"), "hex": hex(&long), "pad_to": 100_000, "pad": 7}},
        // Last, on the same link: garbage the master counts once all the above
        // have been routed.
        {"put": {"key": f.key("report/lift-1"), "hex": "00ff"}},
    ]));
    assert_eq!(lines[0]["open"], true, "{lines:?}");
    let counted = wait_for(Duration::from_secs(30), "the marker to be counted", || {
        let s = f.status();
        (s["refused"]["garbage"].as_u64() >= Some(1)).then_some(s)
    });
    let refused = &counted["refused"];
    assert_eq!(
        refused["oversized"], 5,
        "three report bombs, a heartbeat bomb and a 100 kB report: {refused:#}"
    );
    assert_eq!(refused["garbage"], 1, "{refused:#}");
    assert_eq!(refused_on(&counted, &f.key("report/lift-1")), 5);
    assert_eq!(refused_on(&counted, &f.key("heartbeat/lift-1")), 1);
    assert_eq!(
        refused["by_key"][f.key("report/lift-1")]["oversized"],
        4,
        "counted under its key and reason: {refused:#}"
    );
    assert_eq!(
        master_process(&f),
        before,
        "the same master, never restarted"
    );
    let result = f.finish();
    assert_eq!(result["success"], true, "{:#}", result["closed_reason"]);
    assert_eq!(result["faults"], serde_json::json!([]), "nothing happened");
}

/// Junk connections to `port` until `stop`: connect and close, random bytes, a
/// half TLS hello, or a silent connection held a while; at most `max` in all.
fn flood(
    port: u16,
    stop: Arc<AtomicBool>,
    max: u64,
) -> (std::thread::JoinHandle<()>, Arc<AtomicU64>) {
    let sent = Arc::new(AtomicU64::new(0));
    let n = sent.clone();
    let t = std::thread::spawn(move || {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let mut silent = Vec::new();
        while !stop.load(Ordering::Relaxed) && n.load(Ordering::Relaxed) < max {
            let Ok(mut s) = TcpStream::connect(("127.0.0.1", port)) else {
                continue;
            };
            match n.load(Ordering::Relaxed) % 4 {
                0 => {}
                1 => {
                    let junk: Vec<u8> = (0..rng.gen_range(1..512)).map(|_| rng.r#gen()).collect();
                    let _ = s.write_all(&junk);
                }
                // The first bytes of a TLS record (a handshake of 0x4000 bytes), never
                // finished.
                2 => {
                    let _ = s.write_all(&[0x16, 0x03, 0x01, 0x40, 0x00, 0x01]);
                }
                _ => {
                    silent.push(s);
                    if silent.len() > 8 {
                        silent.remove(0);
                    }
                    n.fetch_add(1, Ordering::Relaxed);
                    // 50 connections a second, more than twice the red team's 20.
                    std::thread::sleep(Duration::from_millis(20));
                    continue;
                }
            }
            drop(s);
            n.fetch_add(1, Ordering::Relaxed);
            std::thread::sleep(Duration::from_millis(20));
        }
    });
    (t, sent)
}

fn incarnation(status: &Value, robot: &str) -> Option<u64> {
    status["robots"]
        .as_array()?
        .iter()
        .find(|r| r["id"] == robot)?["incarnation"]
        .as_u64()
}

#[test]
fn junk_connections_to_the_masters_port_keep_no_agent_and_no_operator_out() {
    let _guard = fleet_lock();
    let mut f = start("task3", "junk", "1", &["--restarts", "2"]);
    let running = f.running();
    let port: u16 = f
        .endpoint
        .rsplit(':')
        .next()
        .and_then(|p| p.parse().ok())
        .expect("port");
    let first = incarnation(&running, "lift-2").expect("lift-2 admitted");
    let stop = Arc::new(AtomicBool::new(false));
    let (flooder, sent) = flood(port, stop.clone(), 5_000);
    wait_for(Duration::from_secs(10), "the flood to start", || {
        (sent.load(Ordering::Relaxed) > 50).then_some(())
    });
    // During the flood: the operator's status answers, and a killed agent comes
    // back (a new TLS session through its link) within its normal time.
    let o = fleet(
        &["status", "--json", "--run", f.out.to_str().expect("utf-8")],
        Duration::from_secs(30),
    );
    o.assert_success();
    let v: Value = serde_json::from_str(&o.stdout).expect("status JSON");
    assert!(
        v["master"]["status"].is_object(),
        "the master answered the operator during the flood: {}",
        o.stdout
    );
    fleet(
        &[
            "kill",
            "lift-2",
            "--signal",
            "KILL",
            "--run",
            f.out.to_str().expect("utf-8"),
        ],
        Duration::from_secs(30),
    )
    .assert_success();
    let started = Instant::now();
    wait_for(
        Duration::from_secs(30),
        "lift-2 back in during the flood",
        || {
            let s = f.status();
            (incarnation(&s, "lift-2") > Some(first)).then_some(())
        },
    );
    let back_s = started.elapsed().as_secs_f64();
    let during = sent.load(Ordering::Relaxed);
    stop.store(true, Ordering::Relaxed);
    flooder.join().expect("flood thread");
    eprintln!("lift-2 back after {back_s:.2} s, {during} junk connections meanwhile");
    let result = f.finish();
    assert_eq!(
        result["program_completed"], true,
        "the fleet finished: {:#}",
        result["closed_reason"]
    );
    let log = std::fs::read_to_string(f.out.join("logs/master.log")).unwrap_or_default();
    let failures = log.matches("TLS handshake").count();
    assert!(
        failures < 40,
        "failed handshakes are logged at most once per interval, not once each ({failures} lines)"
    );
}
