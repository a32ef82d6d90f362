//! The shore link between two Zenoh sessions on 127.0.0.1 with explicit TCP endpoints
//! (no scouting): what an authenticated shore receives, which orders reach the set, and
//! that a shore without credentials gets neither.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use runtime::ipc::{create_node, Inlet, Outlet};
use runtime::MissionClock;
use services::{Header, ServiceNames, ShoreCommand, ShoreOrder, VesselState};
use shore_link::link::ShoreLink;
use shore_link::session::{self, Endpoints};
use shore_link::wire;
use zenoh::Wait;

fn free_endpoint() -> String {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("tcp/{}", listener.local_addr().unwrap())
}

fn private_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
    path
}

struct Vessel {
    link: ShoreLink,
    _session: zenoh::Session,
    node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    names: ServiceNames,
}

/// Ports, session and node closed, the namespace's last files go, as at a process's
/// exit: the test leaves nothing in /dev/shm.
fn finish(v: Vessel) {
    let Vessel {
        link,
        _session,
        node,
        names,
    } = v;
    drop(link);
    let _ = _session.close().wait();
    drop(node);
    runtime::ipc::release_namespace_if_unused(&names);
    assert!(
        runtime::ipc::leftover_files(&names).is_empty(),
        "{:?}",
        runtime::ipc::leftover_files(&names)
    );
}

fn vessel(tag: &str, endpoint: &str, dictionary: Option<&Path>) -> Vessel {
    let names = ServiceNames::new(&format!("shore{tag}{}", std::process::id())).unwrap();
    let node = create_node(&names, "test").unwrap();
    let endpoints = Endpoints {
        listen: vec![endpoint.to_owned()],
        connect: Vec::new(),
    };
    let session = session::open(
        session::vessel_config(&endpoints, dictionary).unwrap(),
        "vessel",
    )
    .unwrap();
    let clock = MissionClock {
        epoch_ns: runtime::clock::monotonic_ns(),
        time_scale: 1.0,
    };
    let forwarded = [("vessel_state".to_owned(), 10.0)];
    let link = ShoreLink::open(
        &node,
        &session,
        &names,
        &forwarded,
        dictionary.is_some(),
        clock,
    )
    .unwrap();
    Vessel {
        names,
        node,
        link,
        _session: session,
    }
}

fn state(k: u64) -> VesselState {
    VesselState {
        header: Header::new(k, k as f64 * 0.001),
        x: k as f64 * 1e-3,
        u: 0.13,
        ..Default::default()
    }
}

/// Pumps the link until `done` or 5 s.
fn pump_until(link: &mut ShoreLink, mut done: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline {
        link.pump().unwrap();
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}

/// Sends `order` from `shore` and returns the link's answer.
fn order(v: &mut Vessel, shore: &zenoh::Session, order: &str) -> String {
    let ns = v.names.namespace().to_owned();
    let acks = shore
        .declare_subscriber(wire::key(&ns, wire::COMMAND_ACK_LEAF))
        .wait()
        .unwrap();
    // Let the subscription reach the link, then send.
    pump_until(&mut v.link, || false_after(Duration::from_millis(300)));
    shore
        .put(wire::key(&ns, wire::COMMAND_LEAF), order)
        .wait()
        .unwrap();
    let mut answer = None;
    pump_until(&mut v.link, || {
        answer = acks.try_recv().ok().flatten();
        answer.is_some()
    });
    let answer = answer.expect("the link answers every order");
    answer.payload().try_to_string().unwrap().into_owned()
}

fn false_after(d: Duration) -> bool {
    std::thread::sleep(d);
    false
}

#[test]
fn an_authenticated_shore_gets_exactly_the_decimated_samples_and_its_orders_reach_the_set() {
    let dir = std::env::temp_dir().join(format!("shore-link-a-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let dictionary = private_file(&dir, "dictionary", "skipper:s3cret\n");
    let credentials = private_file(&dir, "shore", "skipper:s3cret\n");
    let endpoint = free_endpoint();
    let mut v = vessel("a", &endpoint, Some(&dictionary));
    let states = Outlet::<VesselState>::new(&v.node, &v.names.vessel_state()).unwrap();
    let orders = Inlet::<ShoreCommand>::new(&v.node, &v.names.shore_command()).unwrap();

    let shore = session::open(
        session::shore_config(&endpoint, Some(&credentials)).unwrap(),
        "shore",
    )
    .unwrap();
    let key = wire::key(v.names.namespace(), "vessel_state");
    let received = shore.declare_subscriber(&key).wait().unwrap();
    pump_until(&mut v.link, || false_after(Duration::from_millis(300)));
    // One second of a 1 kHz stream, forwarded at 10 Hz.
    for k in 0..1000 {
        states.publish(state(k)).unwrap();
        if k % 100 == 99 {
            v.link.pump().unwrap();
        }
    }
    let mut got = Vec::new();
    pump_until(&mut v.link, || {
        while let Ok(Some(s)) = received.try_recv() {
            got.push(s);
        }
        got.len() >= 10
    });
    std::thread::sleep(Duration::from_millis(200));
    while let Ok(Some(s)) = received.try_recv() {
        got.push(s);
    }
    assert_eq!(got.len(), 10, "one sample per 0.1 s slot");
    for (i, sample) in got.iter().enumerate() {
        let encoding = sample.encoding().to_string();
        let decoded: VesselState =
            wire::from_bytes(&encoding, &sample.payload().to_bytes()).unwrap();
        assert_eq!(
            decoded,
            state(i as u64 * 100),
            "the first sample of each slot, whole"
        );
        let attachment = sample.attachment().map(|a| a.to_bytes());
        assert_eq!(wire::link_sequence(attachment.as_deref()), Some(i as u64));
    }
    assert_eq!(
        (v.link.counts.forwarded, v.link.counts.decimated),
        (10, 990)
    );

    assert_eq!(order(&mut v, &shore, "stop"), "accepted stop");
    let mut taken = Vec::new();
    orders.drain(|c| taken.push(*c)).unwrap();
    assert_eq!(taken.len(), 1);
    assert_eq!(taken[0].order(), Some(ShoreOrder::Stop));
    assert!(taken[0].validate().is_ok());
    let refused = order(&mut v, &shore, "scuttle");
    assert!(
        refused.starts_with("refused: `scuttle` is not an order"),
        "{refused}"
    );
    assert_eq!(orders.drain(|_| ()).unwrap(), 0, "nothing reached the set");
    assert_eq!(
        (v.link.counts.orders_accepted, v.link.counts.orders_refused),
        (1, 1)
    );
    shore.close().wait().unwrap();
    drop((states, orders));
    finish(v);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_shore_without_the_credentials_is_refused_and_a_link_without_them_takes_no_order() {
    let dir = std::env::temp_dir().join(format!("shore-link-b-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let dictionary = private_file(&dir, "dictionary", "skipper:s3cret\n");
    let wrong = private_file(&dir, "wrong", "skipper:guess\n");
    let endpoint = free_endpoint();
    let guarded = vessel("b", &endpoint, Some(&dictionary));
    // Zenoh refuses both at the handshake: no session, so no key of the vessel's.
    let without = session::open(session::shore_config(&endpoint, None).unwrap(), "shore");
    assert!(without.is_err(), "a peer without credentials connected");
    let guessing = session::open(
        session::shore_config(&endpoint, Some(&wrong)).unwrap(),
        "shore",
    );
    assert!(guessing.is_err(), "a wrong password connected");
    finish(guarded);

    let open_endpoint = free_endpoint();
    let mut open = vessel("c", &open_endpoint, None);
    let orders = Inlet::<ShoreCommand>::new(&open.node, &open.names.shore_command()).unwrap();
    let anyone = session::open(
        session::shore_config(&open_endpoint, None).unwrap(),
        "shore",
    )
    .unwrap();
    let answer = order(&mut open, &anyone, "stop");
    assert!(answer.contains("no credentials file"), "{answer}");
    assert_eq!(orders.drain(|_| ()).unwrap(), 0);
    anyone.close().wait().unwrap();
    drop(orders);
    finish(open);
    std::fs::remove_dir_all(&dir).unwrap();
}
