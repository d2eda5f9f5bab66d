//! A target that fills up part-way (ENOSPC after a byte budget): the error names the file,
//! nothing is written after it, and what reached the "disk" reads back as a truncated
//! recording with the header and the frames of every complete chunk.

mod common;

use std::io::{Cursor, Seek, SeekFrom, Write};
use std::sync::{Arc, Mutex};

use common::{frame, info};
use recorder::*;

/// A seekable in-memory disk of `capacity` bytes; writes past it fail with ENOSPC.
#[derive(Clone)]
struct SmallDisk {
    data: Arc<Mutex<Cursor<Vec<u8>>>>,
    capacity: u64,
    writes_after_full: Arc<Mutex<u64>>,
}

impl Write for SmallDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut c = self.data.lock().unwrap();
        let room = self.capacity.saturating_sub(c.position()) as usize;
        if room == 0 {
            *self.writes_after_full.lock().unwrap() += 1;
            return Err(std::io::Error::from_raw_os_error(28));
        }
        let n = room.min(buf.len());
        c.write_all(&buf[..n])?;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for SmallDisk {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.data.lock().unwrap().seek(pos)
    }
}

#[test]
fn a_full_disk_stops_the_recorder_and_leaves_a_readable_prefix() {
    let disk = SmallDisk {
        data: Arc::new(Mutex::new(Cursor::new(Vec::new()))),
        capacity: 60_000,
        writes_after_full: Arc::new(Mutex::new(0)),
    };
    let opts = RecorderOptions {
        chunk_size_bytes: 8 * 1024,
        zstd: false,
        frame_transform: true,
    };
    let mut rec = Recorder::from_writer(disk.clone(), "small-disk.mcap", &info(), &opts).unwrap();
    let mut written = 0u64;
    let err = loop {
        match rec.write_frame(&frame(written)) {
            Ok(()) => written += 1,
            Err(e) => break e,
        }
        assert!(written < 100_000, "the disk never filled");
    };
    let text = smartbridge::chain_text(&err);
    assert!(text.contains("small-disk.mcap"), "{text}");
    assert_eq!(text.matches("No space left on device").count(), 1, "{text}");
    assert!(rec.failure().is_some());
    // Nothing more is attempted: later writes and the abort are refused by the recorder.
    let attempts = *disk.writes_after_full.lock().unwrap();
    let again = rec.write_frame(&frame(written + 1)).unwrap_err();
    assert!(
        matches!(again, RecorderError::AfterFailure { .. }),
        "{again}"
    );
    assert!(rec.abort(5 * written, "disk full").is_err());
    assert_eq!(*disk.writes_after_full.lock().unwrap(), attempts);

    let bytes = disk.data.lock().unwrap().get_ref().clone();
    assert_eq!(bytes.len(), 60_000);
    let r = collect(RecordingReader::from_reader(
        Cursor::new(bytes),
        "small-disk.mcap",
    ))
    .unwrap();
    assert!(matches!(r.end, EndOfData::Truncated { .. }), "{:?}", r.end);
    assert_eq!(r.header.name, "unit");
    // Every frame of the complete chunks is there, in order, as written.
    assert!(r.frames.len() > 10, "{} frames", r.frames.len());
    assert!((r.frames.len() as u64) < written);
    for (k, f) in r.frames.iter().enumerate() {
        assert_eq!(*f, frame(k as u64));
    }
}
