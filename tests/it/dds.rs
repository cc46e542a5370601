//! What the node's DDS (RustDDS) puts on the wire for a burst of a reliable
//! writer, datagram by datagram: the burst is cut into datagrams at the path
//! MTU, and the HEARTBEAT closing each datagram must announce only samples that
//! datagram and those before it carried. A HEARTBEAT that announces a sample
//! still waiting for the next datagram makes Cyclone DDS's volatile readers lose
//! it: they take a writer's first HEARTBEAT as the start of their history,
//! acknowledge the announced sample unseen and discard it when it arrives
//! (patches/README.md). RustDDS 0.15.1 as released failed this test when it
//! was written; the patched copy in patches/ passes it.
//!
//! Two participants of this process on loopback (a writer and a reader); the
//! writer sends user data to the reader's multicast locator, and a socket of
//! the test that joins the same group on the same port gets a copy of every
//! datagram. It starts DDS, so it runs only in a network namespace whose one
//! interface is loopback (`launch_scripts/netns_run.sh`, as
//! `launch_scripts/test.sh` runs the Rust tests); elsewhere it runs itself
//! again through that script and passes only when it passed there.
use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::net::Ipv4Addr;
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use rustdds::no_key::{DataReader, DataWriter};
use rustdds::policy::{Durability, History, Reliability};
use rustdds::{
    CDRDeserializerAdapter, CDRSerializerAdapter, DomainParticipant, DomainParticipantBuilder,
    QosPolicies, QosPolicyBuilder, RTPSEntity, TopicKind,
};
use serde::{Deserialize, Serialize};
use socket2::{Domain, Protocol, Socket, Type};

/// A DDS domain of its own (the namespace keeps it from everything else).
const DOMAIN: u16 = 171;
/// Samples of the burst (after one sample that proves both sides matched).
const BURST: u32 = 120;
/// Generous bound of every wait (a shared, loaded machine).
const WAIT: Duration = Duration::from_secs(60);

#[derive(Serialize, Deserialize, Clone, Debug)]
struct Blob {
    id: u32,
    payload: Vec<u8>,
}

type Writer = DataWriter<Blob, CDRSerializerAdapter<Blob>>;
type Reader = DataReader<Blob, CDRDeserializerAdapter<Blob>>;

#[test]
fn every_heartbeat_of_a_burst_cut_at_the_mtu_announces_only_samples_already_carried() {
    if !only_loopback() {
        return in_a_namespace(
            "dds::every_heartbeat_of_a_burst_cut_at_the_mtu_announces_only_samples_already_carried",
        );
    }
    let mtu = loopback_mtu();
    let sniffer = Sniffer::start();
    let (writer_side, reader_side) = (participant(), participant());
    let (writer, mut reader) = endpoints(&writer_side, &reader_side);
    let prefix_and_id = writer.guid().to_bytes();

    // Samples of id 0 until one arrives: then the writer and the reader have
    // matched each other (a volatile sample written before is lost).
    let mut received = BTreeSet::new();
    let mut written: i64 = 0;
    wait_until("the reader to receive a first sample", || {
        take_all(&mut reader, &mut received);
        if received.is_empty() {
            writer
                .write(blob(0, 16), None)
                .expect("write a first sample");
            written += 1;
        }
        !received.is_empty()
    });

    // The burst: small samples that several go in one datagram, and two
    // samples too large for one (fragments), first and in the middle.
    let small = mtu / 4;
    // A datagram this long has no room for one more small sample within the
    // MTU (RustDDS's budget: the MTU less 48 bytes of IP and UDP headers).
    let full = mtu - 48 - small;
    for id in 1..=BURST {
        let size = if id == 1 || id == BURST / 2 {
            3 * mtu
        } else {
            small
        };
        writer
            .write(blob(id, size), None)
            .expect("write a sample of the burst");
    }
    wait_until("the reader to receive the whole burst", || {
        take_all(&mut reader, &mut received);
        received.len() == BURST as usize + 1
    });
    let burst = written + 1..=written + i64::from(BURST);
    let captured = |wire: &Wire| burst.clone().all(|sn| wire.carried.contains(&sn));
    wait_until("the capture to hold every sample of the burst", || {
        captured(&Wire::of(
            &sniffer.datagrams(),
            &prefix_and_id,
            full,
            written,
        ))
    });
    let datagrams = sniffer.stop();
    let wire = Wire::of(&datagrams, &prefix_and_id, full, written);

    assert!(
        captured(&wire),
        "the capture lacks samples of the burst: carried {:?}",
        wire.carried
    );
    assert!(
        datagrams.iter().all(|d| d.len() <= mtu - 28),
        "a datagram larger than the loopback MTU {mtu}"
    );
    assert!(
        wire.cut_bursts > 0,
        "the burst was never cut at the MTU (no full datagram of several samples followed by one with more): {} datagrams",
        wire.datagrams
    );
    assert!(
        wire.heartbeats > 0,
        "no HEARTBEAT of the writer in the capture"
    );
    assert!(
        wire.overclaims.is_empty(),
        "HEARTBEATs announcing samples not sent yet (datagram, announced last, last carried so far): {:?}",
        &wire.overclaims[..wire.overclaims.len().min(10)]
    );
}

/// Set on the run inside the namespace (which must then find only loopback).
const INSIDE: &str = "COALITION_DDS_TEST_INSIDE";

/// Runs the test `name` of this binary inside `launch_scripts/netns_run.sh`
/// (a loopback-only network namespace) and requires that it ran and passed.
fn in_a_namespace(name: &str) {
    assert!(
        std::env::var_os(INSIDE).is_none(),
        "netns_run.sh gave a namespace with more than loopback"
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/launch_scripts/netns_run.sh");
    let out = std::process::Command::new("bash")
        .arg(script)
        .arg(std::env::current_exe().expect("the test binary"))
        .args(["--exact", name, "--test-threads", "1"])
        .env(INSIDE, "1")
        .output()
        .expect("run launch_scripts/netns_run.sh");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "inside the namespace: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Whether this process's network namespace has no interface but loopback
/// (`/proc/self/net/dev` lists the interfaces of the caller's namespace).
fn only_loopback() -> bool {
    let Ok(text) = std::fs::read_to_string("/proc/self/net/dev") else {
        return false;
    };
    let names: Vec<&str> = text
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next())
        .map(str::trim)
        .collect();
    names == ["lo"]
}

/// The loopback interface's MTU in this namespace (what RustDDS cuts at).
fn loopback_mtu() -> usize {
    let out = std::process::Command::new("ip")
        .args(["-o", "link", "show", "lo"])
        .output()
        .expect("run ip link show lo");
    let text = String::from_utf8_lossy(&out.stdout);
    let mut words = text.split_whitespace();
    words
        .find(|w| *w == "mtu")
        .and_then(|_| words.next())
        .and_then(|m| m.parse().ok())
        .unwrap_or_else(|| panic!("no mtu in `ip link show lo`: {text}"))
}

fn participant() -> DomainParticipant {
    DomainParticipantBuilder::new(DOMAIN)
        .with_only_networks([Ipv4Addr::LOCALHOST])
        .build()
        .expect("create a participant on loopback")
}

fn qos() -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_secs(10),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1000 })
        .build()
}

fn endpoints(writer_side: &DomainParticipant, reader_side: &DomainParticipant) -> (Writer, Reader) {
    let topic = |p: &DomainParticipant| {
        p.create_topic(
            "burst".to_string(),
            "test::Blob".to_string(),
            &qos(),
            TopicKind::NoKey,
        )
        .expect("create the topic")
    };
    let writer = writer_side
        .create_publisher(&qos())
        .expect("create a publisher")
        .create_datawriter_no_key::<Blob, CDRSerializerAdapter<Blob>>(&topic(writer_side), None)
        .expect("create the writer");
    let reader = reader_side
        .create_subscriber(&qos())
        .expect("create a subscriber")
        .create_datareader_no_key::<Blob, CDRDeserializerAdapter<Blob>>(&topic(reader_side), None)
        .expect("create the reader");
    (writer, reader)
}

fn blob(id: u32, size: usize) -> Blob {
    Blob {
        id,
        payload: vec![(id % 251) as u8; size],
    }
}

fn take_all(reader: &mut Reader, received: &mut BTreeSet<u32>) {
    while let Ok(Some(sample)) = reader.take_next_sample() {
        received.insert(sample.value().id);
    }
}

/// Polls `done` until it holds; panics naming `what` after `WAIT`.
fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + WAIT;
    while !done() {
        assert!(
            Instant::now() < deadline,
            "timed out after {WAIT:?} waiting for {what}"
        );
        thread::sleep(Duration::from_millis(10));
    }
}

/// A packet socket on loopback that keeps the UDP payload of every IPv4
/// datagram (what `tcpdump -i lo udp` shows), each once.
struct Sniffer {
    datagrams: Arc<Mutex<Vec<Vec<u8>>>>,
    stop: Arc<AtomicBool>,
    thread: JoinHandle<()>,
}

/// `PACKET_IGNORE_OUTGOING` (linux/if_packet.h; not in the libc crate): on
/// loopback every packet passes twice, once outgoing and once incoming.
const PACKET_IGNORE_OUTGOING: libc::c_int = 23;

impl Sniffer {
    fn start() -> Sniffer {
        let ipv4 = Protocol::from(i32::from(0x0800u16.to_be()));
        let socket = Socket::new(Domain::PACKET, Type::DGRAM, Some(ipv4))
            .expect("a packet socket (root in the test's network namespace)");
        let one: libc::c_int = 1;
        // SAFETY: a valid socket descriptor and a pointer to an int of the given size.
        let set = unsafe {
            libc::setsockopt(
                socket.as_raw_fd(),
                libc::SOL_PACKET,
                PACKET_IGNORE_OUTGOING,
                (&one as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        assert_eq!(
            set,
            0,
            "PACKET_IGNORE_OUTGOING: {}",
            std::io::Error::last_os_error()
        );
        socket.set_recv_buffer_size(4 << 20).expect("SO_RCVBUF");
        socket
            .set_read_timeout(Some(Duration::from_millis(20)))
            .expect("a read timeout");
        let datagrams = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (kept, stopped) = (Arc::clone(&datagrams), Arc::clone(&stop));
        let thread = thread::spawn(move || {
            let mut buf = vec![0u8; 1 << 17];
            while !stopped.load(Ordering::Relaxed) {
                if let Ok(n) = (&socket).read(&mut buf) {
                    if let Some(payload) = udp_payload(&buf[..n]) {
                        kept.lock().expect("capture lock").push(payload.to_vec());
                    }
                }
            }
        });
        Sniffer {
            datagrams,
            stop,
            thread,
        }
    }

    fn datagrams(&self) -> Vec<Vec<u8>> {
        self.datagrams.lock().expect("capture lock").clone()
    }

    fn stop(self) -> Vec<Vec<u8>> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().expect("the capture thread");
        Arc::try_unwrap(self.datagrams)
            .expect("capture owned")
            .into_inner()
            .expect("capture lock")
    }
}

/// The UDP payload of an IPv4 packet (none for another protocol).
fn udp_payload(packet: &[u8]) -> Option<&[u8]> {
    let header = usize::from(packet.first()? & 0x0f) * 4;
    let total = usize::from(u16::from_be_bytes([*packet.get(2)?, *packet.get(3)?]));
    if *packet.get(9)? != 17 || packet.len() < total || total < header + 8 {
        return None;
    }
    Some(&packet[header + 8..total])
}

/// One RTPS submessage of the writer under test.
#[derive(Debug)]
enum Sub {
    Data(i64),
    Frag {
        sn: i64,
        first: u32,
        count: u32,
        total: u32,
    },
    Heartbeat {
        last: i64,
    },
}

/// The writer's submessages of one datagram (none if another participant
/// sent it). `guid` is the writer's GUID: prefix (12 bytes) and entity id.
fn submessages(datagram: &[u8], guid: &[u8; 16]) -> Vec<Sub> {
    if datagram.len() < 20 || &datagram[..4] != b"RTPS" || datagram[8..20] != guid[..12] {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut at = 20;
    while at + 4 <= datagram.len() {
        let (id, little) = (datagram[at], datagram[at + 1] & 1 == 1);
        let u16_at = |i: usize| {
            let b = [datagram[i], datagram[i + 1]];
            if little {
                u16::from_le_bytes(b)
            } else {
                u16::from_be_bytes(b)
            }
        };
        let u32_at = |i: usize| {
            let b = [
                datagram[i],
                datagram[i + 1],
                datagram[i + 2],
                datagram[i + 3],
            ];
            if little {
                u32::from_le_bytes(b)
            } else {
                u32::from_be_bytes(b)
            }
        };
        let sn_at = |i: usize| (i64::from(u32_at(i) as i32) << 32) + i64::from(u32_at(i + 4));
        let length = usize::from(u16_at(at + 2));
        let body = at + 4;
        let end = if length == 0 {
            datagram.len()
        } else {
            (body + length).min(datagram.len())
        };
        let writer_at =
            |offset: usize| datagram.get(body + offset..body + offset + 4) == Some(&guid[12..]);
        match id {
            0x15 if writer_at(8) => out.push(Sub::Data(sn_at(body + 12))),
            0x16 if writer_at(8) => {
                let (size, fragment) = (u32_at(body + 28), u32::from(u16_at(body + 26)));
                out.push(Sub::Frag {
                    sn: sn_at(body + 12),
                    first: u32_at(body + 20),
                    count: u32::from(u16_at(body + 24)),
                    total: size.div_ceil(fragment),
                });
            }
            0x07 if writer_at(4) => out.push(Sub::Heartbeat {
                last: sn_at(body + 16),
            }),
            _ => {}
        }
        at = end;
    }
    out
}

/// The capture read in order: which samples went out whole, how often a burst
/// was cut at the MTU, and every HEARTBEAT that announced more than had gone
/// out by then.
struct Wire {
    carried: BTreeSet<i64>,
    datagrams: usize,
    heartbeats: usize,
    /// Full datagrams of several samples after which a later datagram carried
    /// a higher one (the burst went on in the next datagram).
    cut_bursts: usize,
    /// (datagram index, HEARTBEAT's last, highest sample carried so far).
    overclaims: Vec<(usize, i64, i64)>,
}

impl Wire {
    /// `full`: the length from which a datagram counts as full; `before`: the
    /// samples written before the burst, counted as gone out (those written
    /// before the reader matched went to no one and are not in the capture).
    fn of(datagrams: &[Vec<u8>], guid: &[u8; 16], full: usize, before: i64) -> Wire {
        let mut wire = Wire {
            carried: BTreeSet::new(),
            datagrams: 0,
            heartbeats: 0,
            cut_bursts: 0,
            overclaims: Vec::new(),
        };
        let mut fragments: BTreeMap<i64, BTreeSet<u32>> = BTreeMap::new();
        let mut several_up_to: Vec<i64> = Vec::new();
        for (index, datagram) in datagrams.iter().enumerate() {
            let subs = submessages(datagram, guid);
            if subs.is_empty() {
                continue;
            }
            wire.datagrams += 1;
            let data = subs.iter().filter(|s| matches!(s, Sub::Data(_))).count();
            for sub in subs {
                match sub {
                    Sub::Data(sn) => {
                        wire.carried.insert(sn);
                    }
                    Sub::Frag {
                        sn,
                        first,
                        count,
                        total,
                    } => {
                        let got = fragments.entry(sn).or_default();
                        got.extend(first..first + count);
                        if got.len() as u32 >= total {
                            wire.carried.insert(sn);
                        }
                    }
                    Sub::Heartbeat { last } => {
                        wire.heartbeats += 1;
                        let carried = wire.carried.last().copied().unwrap_or(0).max(before);
                        if last > carried {
                            wire.overclaims.push((index, last, carried));
                        }
                    }
                }
            }
            let highest = wire.carried.last().copied().unwrap_or(0);
            wire.cut_bursts += several_up_to
                .iter()
                .filter(|&&up_to| highest > up_to)
                .count();
            several_up_to.retain(|&up_to| highest <= up_to);
            if data > 1 && datagram.len() >= full {
                several_up_to.push(highest);
            }
        }
        wire
    }
}
