//! NMEA datagram in to `VesselState` out, through `bridge-proc` (docs/bridge.md): the
//! bench sends GGA fixes over UDP loopback to a bridge running alone on a realtime
//! mission, and times each from `send` to the arrival of the first state that fused it.
//!
//! Which state fused a fix: the bridge drains its sockets right after waking for a tick
//! and publishes that tick's state next, and it stamps each GNSS sample with the
//! mission time it drained it. So fix j went into the state of the latest tick at or
//! before that stamp. The bridge publishes on its ticks, so the figure holds the wait for
//! the next tick (half a period on average) as well as the bridge's own work.

use std::net::UdpSocket;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use runtime::clock::monotonic_ns;
use runtime::histogram::new_ns;
use runtime::ipc::{create_node, Inlet};
use services::{GnssSample, ServiceNames, VesselState};

/// What one run measured.
pub struct NmeaResult {
    pub latency: hdrhistogram::Histogram<u64>,
    /// From the bridge draining the fix to the state's arrival: its own work, without
    /// the wait for the tick.
    pub inside: hdrhistogram::Histogram<u64>,
    pub sent: u64,
    /// Fixes that never came back as a GNSS sample.
    pub lost: u64,
    pub tick_hz: f64,
    pub fix_rate_hz: f64,
}

/// Fixes 47.3 ms apart: incommensurate with the 10 ms ticks, so the fixes land at every
/// phase of a tick rather than at one.
const FIX_PERIOD_S: f64 = 0.0473;
const TICK_HZ: f64 = 100.0;

fn mission(namespace: &str, port: u16, seconds: f64) -> String {
    format!(
        "name = \"nmea-bench\"\nnamespace = \"{namespace}\"\nmode = \"realtime\"\nduration = {seconds}\n\
         [reference]\n[controller]\n[plant]\nrate_hz = {TICK_HZ}\n\
         [bridge]\nnmea_udp = \"127.0.0.1:{port}\"\norigin_lat_deg = 63.43\norigin_lon_deg = 10.39\n"
    )
}

/// A free UDP port on loopback (taken, then let go for the bridge).
fn free_port() -> Result<u16> {
    Ok(UdpSocket::bind("127.0.0.1:0")?.local_addr()?.port())
}

pub fn run(
    bin_dir: &Path,
    work_dir: &Path,
    namespace: &str,
    seconds: f64,
    warmup_s: f64,
) -> Result<NmeaResult> {
    std::fs::create_dir_all(work_dir)?;
    let port = free_port()?;
    let total_s = warmup_s + seconds + 1.0;
    std::fs::write(
        work_dir.join("mission.toml"),
        mission(namespace, port, total_s),
    )?;
    let names = ServiceNames::new(namespace)?;
    let node = create_node(&names, "latency-bench-nmea")?;
    let states = Inlet::<VesselState>::with_buffer(&node, &names.vessel_state(), 4096)?;
    let fixes = Inlet::<GnssSample>::with_buffer(&node, &names.gnss(), 4096)?;
    let epoch = monotonic_ns() + 500_000_000;
    let log = work_dir.join("bridge-proc.log");
    let mut child = Command::new(bin_dir.join("bridge-proc"))
        .arg("--mission")
        .arg(work_dir.join("mission.toml"))
        .args(["--epoch-ns", &epoch.to_string()])
        .arg("--state-dir")
        .arg(work_dir.join("state"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log)?)
        .spawn()
        .context("starting bridge-proc")?;
    let waited_on = crate::stop::WaitedOn::new(&child);
    let sent = send_and_collect(port, epoch, total_s - 0.5, &states, &fixes);
    drop(waited_on);
    let status = child.wait()?;
    crate::stop::check()?;
    let (sends, got_states, got_fixes) = sent?;
    if !status.success() {
        bail!(
            "bridge-proc exited with {status}: {}",
            std::fs::read_to_string(&log).unwrap_or_default()
        );
    }
    Ok(match_up(&sends, &got_states, &got_fixes, epoch, warmup_s))
}

type Collected = (Vec<u64>, Vec<(f64, u64)>, Vec<(u64, f64)>);

/// Sends a fix every FIX_PERIOD_S (a heading first, so the observer starts), and keeps
/// every state (mission time, arrival ns) and GNSS sample (sequence, drain time).
fn send_and_collect(
    port: u16,
    epoch: u64,
    seconds: f64,
    states: &Inlet<VesselState>,
    fixes: &Inlet<GnssSample>,
) -> Result<Collected> {
    let socket = UdpSocket::bind("127.0.0.1:0")?;
    let to = ("127.0.0.1", port);
    let p = (63.4301, 10.3902);
    let (mut sends, mut got_states, mut got_fixes) = (Vec::new(), Vec::new(), Vec::new());
    while monotonic_ns() < epoch {
        std::thread::sleep(Duration::from_millis(5));
    }
    let began = Instant::now();
    let mut next = 0.0;
    while began.elapsed().as_secs_f64() < seconds {
        if began.elapsed().as_secs_f64() >= next {
            if sends.is_empty() {
                socket.send_to(sentence("HEHDT,10.0,T").as_bytes(), to)?;
            }
            let line = gga(&p);
            sends.push(monotonic_ns());
            socket.send_to(line.as_bytes(), to)?;
            next += FIX_PERIOD_S;
        }
        states.drain(|s| got_states.push((s.header.mission_time_s, monotonic_ns())))?;
        fixes.drain(|f| got_fixes.push((f.header.sequence, f.header.mission_time_s)))?;
        std::thread::sleep(Duration::from_micros(20));
    }
    Ok((sends, got_states, got_fixes))
}

fn sentence(body: &str) -> String {
    let sum = body.bytes().fold(0u8, |a, b| a ^ b);
    format!("${body}*{sum:02X}\r\n")
}

/// A GGA at the UTC of now: its age on arrival is the link's, not a clock offset.
fn gga(p: &(f64, f64)) -> String {
    let utc = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default()
        .as_secs_f64()
        .rem_euclid(86_400.0);
    let (h, m, s) = ((utc / 3600.0) as u32, (utc / 60.0) as u32 % 60, utc % 60.0);
    let lat = format!("{:02}{:010.7}", p.0 as u32, p.0.fract() * 60.0);
    let lon = format!("{:03}{:010.7}", p.1 as u32, p.1.fract() * 60.0);
    sentence(&format!(
        "GPGGA,{h:02}{m:02}{s:05.2},{lat},N,{lon},E,4,12,0.7,0.0,M,0.0,M,,"
    ))
}

/// Fix j (the j-th GNSS sample, the bridge numbers them in order) is in the state of the
/// latest tick at or before its drain time.
fn match_up(
    sends: &[u64],
    states: &[(f64, u64)],
    fixes: &[(u64, f64)],
    epoch: u64,
    warmup_s: f64,
) -> NmeaResult {
    let (mut latency, mut inside) = (new_ns(), new_ns());
    let mut lost = sends.len() as u64;
    for &(sequence, drained) in fixes {
        let Some(&sent) = sends.get(sequence as usize) else {
            continue;
        };
        lost -= 1;
        if (sent.saturating_sub(epoch)) as f64 * 1e-9 < warmup_s {
            continue;
        }
        let i = states.partition_point(|s| s.0 <= drained + 1e-9);
        if let Some(&(_, arrived)) = i.checked_sub(1).and_then(|i| states.get(i)) {
            let _ = latency.record(arrived.saturating_sub(sent).max(1));
            let drained_ns = epoch + (drained * 1e9) as u64;
            let _ = inside.record(arrived.saturating_sub(drained_ns).max(1));
        }
    }
    NmeaResult {
        latency,
        inside,
        sent: sends.len() as u64,
        lost,
        tick_hz: TICK_HZ,
        fix_rate_hz: 1.0 / FIX_PERIOD_S,
    }
}
