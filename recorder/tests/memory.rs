//! Memory stays flat in the run length: ~1e6 messages are written while a counting
//! allocator tracks the live heap.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use recorder::*;

struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

#[expect(
    unsafe_code,
    reason = "a counting global allocator for this test (GlobalAlloc is an unsafe trait)"
)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn a_million_messages_in_flat_memory() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.mcap");
    let opts = RecorderOptions::default();
    let mut rec = Recorder::create(&path, &info(), &opts).unwrap();
    let base = LIVE.load(Ordering::Relaxed);
    let frames: u64 = 170_000; // 6 messages each: 1.02e6 messages, 850 s at 200 Hz
    let (warm, mid) = (20_000, frames / 2);
    let mut peak_first_half = 0;
    let mut f = frame(0);
    for k in 0..frames {
        // Vary a few fields cheaply (the generator's sin calls would dominate the test).
        f.step = 5 * k;
        f.deck.h_m = (k % 1000) as f64 * 1e-5;
        f.lasers_mm[0] = (k % 400) as f64 * 0.1;
        rec.write_frame(&f).unwrap();
        if k == warm {
            PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
        }
        if k == mid {
            peak_first_half = PEAK.load(Ordering::Relaxed) - base;
            PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
        }
    }
    let peak_late = PEAK.load(Ordering::Relaxed) - base;
    let stats = rec.finish().unwrap();
    assert!(stats.messages > 1_000_000);
    let size = std::fs::metadata(&path).unwrap().len();
    // Uncompressed the JSON would be ~1.1 kB per frame; the heap must not hold the run.
    let raw_estimate = frames * 1000;
    eprintln!(
        "messages {}, file {size} B, heap peak first half {peak_first_half} B, second half {peak_late} B",
        stats.messages
    );
    assert!(peak_late < 8 << 20, "heap peak {peak_late} B");
    // Only the summary's chunk index (one small entry per 256 KiB chunk, kept for indexed
    // reading) may grow with the run: below 1 kB per chunk, i.e. < 0.4 % of the data.
    let summary = mcap::Summary::read(&std::fs::read(&path).unwrap())
        .unwrap()
        .unwrap();
    let chunks_second_half = summary.chunk_indexes.len() / 2;
    let growth = peak_late.saturating_sub(peak_first_half);
    eprintln!("{chunks_second_half} chunks in the second half, heap growth {growth} B");
    assert!(
        growth < 1024 * chunks_second_half,
        "heap grew from {peak_first_half} B to {peak_late} B in the second half"
    );
    assert!((peak_late as u64) < raw_estimate / 20);
    let stats_in_file = summary.stats.unwrap();
    assert_eq!(stats_in_file.message_count, stats.messages);
    assert!(summary.chunk_indexes.len() > 100, "written in many chunks");
}
