//! The floor: a single-producer single-consumer ring in shared memory. The write index
//! sits alone on its cache line; the payloads follow in 128-byte slots. Handing one
//! sample over is one payload write, one release store, and the reader's acquire load:
//! what any shared-memory IPC costs at least. A ring rather than one slot, so that a
//! reader descheduled for a moment reads late instead of losing samples.

use std::path::Path;
use std::sync::atomic::{fence, AtomicU64, Ordering};

use anyhow::{bail, Context, Result};
use latency_bench::payload::Payload;
use latency_bench::tracker::Tracker;
use runtime::clock::monotonic_ns;

use super::{handshake, RunSpec, Window};

/// 1024 slots ride out a reader stalled for a second at 1 kHz (this VM has stalled one
/// for 63 ms, which lapped a 64-slot ring).
const RING_SLOTS: u64 = 1024;
const SLOT_STRIDE: usize = 128;
const RING_OFFSET: usize = 64;
const RING_BYTES: usize = RING_OFFSET + RING_SLOTS as usize * SLOT_STRIDE;

pub struct SharedRing {
    ptr: *mut u8,
}

impl SharedRing {
    /// Maps `path`, creating it (zeroed) when `create`.
    pub fn map(path: &Path, create: bool) -> Result<Self> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(create)
            .truncate(create)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        if create {
            file.set_len(RING_BYTES as u64)?;
        }
        use std::os::fd::AsRawFd;
        // SAFETY: a shared mapping of a file we hold open, of the length we set; it
        // stays valid after the file is closed.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                RING_BYTES,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            bail!(
                "mmap {}: {}",
                path.display(),
                std::io::Error::last_os_error()
            );
        }
        Ok(Self { ptr: ptr.cast() })
    }

    /// Samples written so far.
    fn head(&self) -> &AtomicU64 {
        // SAFETY: the mapping is page-aligned and outlives &self; an AtomicU64 may alias
        // memory another process accesses atomically.
        unsafe { &*self.ptr.cast::<AtomicU64>() }
    }

    fn slot(&self, k: u64) -> *mut u8 {
        // SAFETY: the slot index is below RING_SLOTS, so the slot ends within RING_BYTES.
        unsafe {
            self.ptr
                .add(RING_OFFSET + (k % RING_SLOTS) as usize * SLOT_STRIDE)
        }
    }

    /// Writer: sample k into its slot, then publish it.
    pub fn write(&self, k: u64, bytes: &[u8]) {
        let slot = self.slot(k);
        for (i, b) in bytes.iter().take(SLOT_STRIDE).enumerate() {
            // SAFETY: within the slot; volatile, because another process reads it.
            unsafe { slot.add(i).write_volatile(*b) };
        }
        self.head().store(k + 1, Ordering::Release);
    }

    /// Reader: the next sample after `tail` into `out`, advancing `tail`. A reader more
    /// than the ring behind skips what was overwritten (counted lost by sequence).
    pub fn try_read(&self, tail: &mut u64, out: &mut [u8]) -> bool {
        let head = self.head().load(Ordering::Acquire);
        if head == *tail {
            return false;
        }
        if head - *tail > RING_SLOTS {
            *tail = head - RING_SLOTS;
        }
        let slot = self.slot(*tail);
        for (i, b) in out.iter_mut().take(SLOT_STRIDE).enumerate() {
            // SAFETY: as in `write`.
            *b = unsafe { slot.add(i).read_volatile() };
        }
        fence(Ordering::Acquire);
        // Overwritten while being read: drop it.
        let intact = self.head().load(Ordering::Relaxed) - *tail <= RING_SLOTS;
        *tail += 1;
        intact
    }
}

impl Drop for SharedRing {
    fn drop(&mut self) {
        // SAFETY: unmapping the mapping made in `map`.
        unsafe { libc::munmap(self.ptr.cast(), RING_BYTES) };
    }
}

/// The floor's receiver: spins on the ring.
pub fn receive<P: Payload>(spec: &RunSpec, tracker: &mut Tracker) -> Result<Window> {
    let ring = SharedRing::map(&spec.shm, false)?;
    let start = handshake(0)?;
    let end = spec.end_ns(start);
    let mut bytes = vec![0u8; std::mem::size_of::<P>()];
    let mut tail = 0;
    let mut polls = 0u32;
    while !tracker.complete() {
        if ring.try_read(&mut tail, &mut bytes) {
            let now = monotonic_ns();
            if let Some(p) = P::from_bytes(&bytes) {
                let (seq, sent) = p.stamp(start);
                tracker.on_sample(seq, now.saturating_sub(sent));
            }
        }
        polls = polls.wrapping_add(1);
        if polls.is_multiple_of(4096) && monotonic_ns() > end {
            break;
        }
        std::hint::spin_loop();
    }
    Ok(Window::new(start, end))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_ring_hands_over_in_order_and_skips_what_a_slow_reader_lost() {
        let path = std::env::temp_dir().join(format!("vtlc-ring-test-{}", std::process::id()));
        let writer = SharedRing::map(&path, true).unwrap();
        let reader = SharedRing::map(&path, false).unwrap();
        let (mut tail, mut out) = (0u64, [0u8; 8]);
        assert!(!reader.try_read(&mut tail, &mut out));
        for k in 0..3u64 {
            writer.write(k, &k.to_le_bytes());
        }
        for k in 0..3u64 {
            assert!(reader.try_read(&mut tail, &mut out));
            assert_eq!(u64::from_le_bytes(out), k);
        }
        // Lapped: more than a ring written, the reader resumes at the oldest still there.
        let last = 3 + RING_SLOTS + 7;
        for k in 3..last {
            writer.write(k, &k.to_le_bytes());
        }
        assert!(reader.try_read(&mut tail, &mut out));
        assert_eq!(u64::from_le_bytes(out), last - RING_SLOTS);
        drop((writer, reader));
        std::fs::remove_file(path).unwrap();
    }
}
