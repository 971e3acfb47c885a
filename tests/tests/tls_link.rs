//! One mutual-TLS link carries a flood both ways at once and never closes.
//!
//! zenoh 1.10.2's TLS link read and wrote one rustls connection from two threads at
//! once (eclipse-zenoh/zenoh#2557). A write that met a read in progress failed with
//! "handshake not complete", and zenoh closed the link. The robot's liveliness token
//! went away and came back, and the master held the fleet for a robot that was fine.
//! The workspace patches the link (vendor/README.md). This test floods a router and a
//! client, both real zenoh sessions on 127.0.0.1 with the fleet's TLS configuration.
//! Every message must arrive, and the client's token must never go away.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use manyhands_deploy::pki::make::{Identity, make_dir};
use manyhands_fleet_bus::zenoh::qos::CongestionControl;
use manyhands_fleet_bus::zenoh::sample::SampleKind;
use manyhands_fleet_bus::zenoh::{Session, Wait};
use manyhands_fleet_bus::{Role, Security, TlsFiles, open};
use manyhands_tests::{free_port, wait_for};

/// How long each end floods the other.
const FLOOD: Duration = Duration::from_secs(3);

/// A hello, shorter than any message of the flood.
const HELLO: &str = "hello";

/// Counts what arrives on `key`: (hellos, the flood's messages).
fn counter(session: &Session, key: &str) -> (Arc<AtomicU64>, Arc<AtomicU64>) {
    let (hellos, flood) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let (h, f) = (hellos.clone(), flood.clone());
    session
        .declare_subscriber(key)
        .callback(move |s| {
            let n = if s.payload().len() == HELLO.len() {
                &h
            } else {
                &f
            };
            n.fetch_add(1, Ordering::Relaxed);
        })
        .background()
        .wait()
        .expect("subscribe");
    (hellos, flood)
}

/// Puts messages on `key` for [`FLOOD`], each sent at once (express: a TLS record
/// of its own) and waiting for room rather than dropped; returns how many.
fn flood(session: Session, key: &'static str) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        let until = Instant::now() + FLOOD;
        let mut i = 0u64;
        while Instant::now() < until {
            // Sizes from a few bytes to a few records' worth, so batches and TLS
            // records of every size cross the link.
            let payload = vec![(i % 251) as u8; 8 + (i as usize * 37) % 3000];
            session
                .put(key, payload)
                .congestion_control(CongestionControl::Block)
                .express(true)
                .wait()
                .expect("put");
            i += 1;
        }
        i
    })
}

/// A pki directory under `dir` for fleet `fleet`: a router listening on 127.0.0.1
/// and a client.
fn router_and_client(dir: &std::path::Path, fleet: &str) -> std::path::PathBuf {
    let pki = dir.join("pki");
    make_dir(
        &pki,
        fleet,
        &[
            Identity {
                name: "router".into(),
                listens_on: vec![IpAddr::V4(Ipv4Addr::LOCALHOST)],
            },
            Identity {
                name: "client".into(),
                listens_on: vec![],
            },
        ],
    )
    .expect("certificates");
    pki
}

#[test]
fn a_tls_link_carries_traffic_both_ways_at_once_without_closing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let pki = router_and_client(dir.path(), "tlslink");
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let router = open(
        &Role::Router {
            listen: vec![endpoint.clone()],
            acl: None,
        },
        &Security::Tls(TlsFiles::in_dir(&pki, "router")),
    )
    .expect("router");
    let client = open(
        &Role::Client {
            connect: vec![endpoint],
        },
        &Security::Tls(TlsFiles::in_dir(&pki, "client")),
    )
    .expect("client");

    let (ups, downs) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let (u, d) = (ups.clone(), downs.clone());
    router
        .liveliness()
        .declare_subscriber("tlslink/alive/*")
        .history(true)
        .callback(move |s| {
            let n = match s.kind() {
                SampleKind::Put => &u,
                SampleKind::Delete => &d,
            };
            n.fetch_add(1, Ordering::Relaxed);
        })
        .background()
        .wait()
        .expect("watch the client");
    let _token = client
        .liveliness()
        .declare_token("tlslink/alive/client")
        .wait()
        .expect("token");
    let (hello_router, at_router) = counter(&router, "tlslink/up");
    let (hello_client, at_client) = counter(&client, "tlslink/down");

    // Until each end hears the other on its key, nothing is counted: what was sent
    // before a declaration reached the far end may be dropped.
    wait_for(
        Duration::from_secs(30),
        "the two ends to hear each other",
        || {
            client.put("tlslink/up", HELLO).wait().expect("put");
            router.put("tlslink/down", HELLO).wait().expect("put");
            (ups.load(Ordering::Relaxed) > 0
                && hello_router.load(Ordering::Relaxed) > 0
                && hello_client.load(Ordering::Relaxed) > 0)
                .then_some(())
        },
    );
    let senders = [
        flood(client.clone(), "tlslink/up"),
        flood(router.clone(), "tlslink/down"),
    ];
    let [up_sent, down_sent] = senders.map(|s| s.join().expect("sender"));
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let (up, down) = (
            at_router.load(Ordering::Relaxed),
            at_client.load(Ordering::Relaxed),
        );
        let lost = downs.load(Ordering::Relaxed);
        assert_eq!(
            lost, 0,
            "the link closed under traffic both ways: the client's token went away \
             ({up} of {up_sent} up, {down} of {down_sent} down delivered)"
        );
        if up == up_sent && down == down_sent {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "not everything arrived: {up} of {up_sent} up, {down} of {down_sent} down"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("{up_sent} messages up and {down_sent} down in {FLOOD:?}");
    assert_eq!(ups.load(Ordering::Relaxed), 1, "the token came up once");
}

/// Strangers' junk connections cost them, not everyone: upstream's accept loop
/// slept 100 ms after each failed handshake, so twenty junk connections a second
/// kept every new session out for as long as they came (and for tens of seconds
/// after a burst). Here a router takes 50 junk connections a second — closed at
/// once, random bytes, half a TLS record, silent ones held open — while new clients
/// open their sessions; each gets in within the bound any client allows itself.
#[test]
fn junk_connections_keep_no_new_session_out() {
    use std::io::Write;
    let dir = tempfile::tempdir().expect("temp dir");
    let pki = router_and_client(dir.path(), "tlsjunk");
    let port = free_port();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let _router = open(
        &Role::Router {
            listen: vec![endpoint.clone()],
            acl: None,
        },
        &Security::Tls(TlsFiles::in_dir(&pki, "router")),
    )
    .expect("router");
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(AtomicU64::new(0));
    let junk = {
        let (stop, sent) = (stop.clone(), sent.clone());
        std::thread::spawn(move || {
            let mut held = Vec::new();
            let mut n = 0u64;
            // Bounded: at most 2,000 connections, whatever happens.
            while !stop.load(Ordering::Relaxed) && n < 2_000 {
                if let Ok(mut s) = std::net::TcpStream::connect(("127.0.0.1", port)) {
                    match n % 4 {
                        0 => {}
                        1 => {
                            let _ = s.write_all(&[n as u8; 97]);
                        }
                        2 => {
                            let _ = s.write_all(&[0x16, 0x03, 0x01, 0x40, 0x00, 0x01]);
                        }
                        _ => {
                            held.push(s);
                            if held.len() > 8 {
                                held.remove(0);
                            }
                        }
                    }
                }
                n += 1;
                sent.store(n, Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(20));
            }
            n
        })
    };
    // Three clients, one after another, each while the flood goes on (a second of
    // it first: upstream's loop was asleep by then).
    for i in 0..3 {
        let from = sent.load(Ordering::Relaxed);
        wait_for(Duration::from_secs(20), "junk connections", || {
            (sent.load(Ordering::Relaxed) >= from + 50).then_some(())
        });
        let client = manyhands_fleet_bus::open_within(
            &Role::Client {
                connect: vec![endpoint.clone()],
            },
            &Security::Tls(TlsFiles::in_dir(&pki, "client")),
            Duration::from_secs(10),
        )
        .unwrap_or_else(|e| panic!("client {i} kept out by the junk: {e}"));
        let _ = client.close().wait();
    }
    stop.store(true, Ordering::Relaxed);
    let n = junk.join().expect("junk thread");
    assert!(n >= 150, "the junk flowed meanwhile ({n} connections)");
}
