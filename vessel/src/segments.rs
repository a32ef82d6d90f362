//! A recording that outlives its recorder. The launcher runs the recorder as a process
//! of its own (`vessel record`), restarted when it dies like any other. Each life writes
//! a segment: the first the recording's own path, the next `<stem>.part<N>.mcap`. A
//! segment whose recorder was killed ends without MCAP's footer, readable up to its last
//! closed chunk (the recorder closes one every second). At the end the launcher joins
//! the segments into the one file (docs/architecture.md, "The recorder"), counting what
//! was published while no recorder ran; a segment is removed only once the joined file
//! is written and synced.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::recorder::{write_options, RecordSummary};

/// The file life `life` (0 first) of the recorder writes.
pub fn segment(base: &Path, life: u32) -> PathBuf {
    if life == 0 {
        return base.to_owned();
    }
    let stem = base
        .file_stem()
        .map_or_else(|| "run".to_owned(), |s| s.to_string_lossy().into_owned());
    base.with_file_name(format!("{stem}.part{life}.mcap"))
}

/// Where life `life` of the recorder leaves its summary at a clean stop.
pub fn summary_file(base: &Path, life: u32) -> PathBuf {
    let name = base.file_name().map_or_else(
        || "run.mcap".to_owned(),
        |s| s.to_string_lossy().into_owned(),
    );
    base.with_file_name(format!(".{name}.summary{life}.json"))
}

fn read_summary(path: &Path) -> Option<RecordSummary> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

/// The recording of `lives` recorder lives at `base`, as one file: as it is where one
/// recorder wrote it to its clean end, joined otherwise.
pub fn finish(base: &Path, lives: u32) -> Result<RecordSummary> {
    anyhow::ensure!(lives > 0, "no recorder ran, so there is no recording");
    let summaries: Vec<Option<RecordSummary>> = (0..lives)
        .map(|life| read_summary(&summary_file(base, life)))
        .collect();
    let summary = match (lives, &summaries[0]) {
        (1, Some(s)) => s.clone(),
        _ => {
            let live_messages = summaries.iter().flatten().map(|s| s.live_messages).sum();
            RecordSummary {
                live_messages,
                ..join(base, lives)?
            }
        }
    };
    for life in 0..lives {
        let _ = std::fs::remove_file(summary_file(base, life));
    }
    Ok(summary)
}

/// Per topic, the last sequence number written, to count across segment boundaries.
#[derive(Default)]
struct Counts {
    summary: RecordSummary,
    last: BTreeMap<String, u32>,
}

impl Counts {
    /// A sample's sequence: a gap inside a segment is a loss the recorder saw; one
    /// across a boundary is the time no recorder ran.
    fn observe(&mut self, topic: &str, sequence: u32, first_in_segment: bool) {
        let s = &mut self.summary;
        *s.messages.entry(topic.to_owned()).or_default() += 1;
        if let Some(&last) = self.last.get(topic) {
            if sequence > last.wrapping_add(1) {
                let missing = u64::from(sequence - last - 1);
                let into = match first_in_segment {
                    true => &mut s.unrecorded,
                    false => &mut s.gaps,
                };
                *into.entry(topic.to_owned()).or_default() += missing;
            } else if sequence <= last {
                *s.restarts.entry(topic.to_owned()).or_default() += 1;
            }
        }
        self.last.insert(topic.to_owned(), sequence);
    }
}

/// Writes every segment's messages, in order, into one file, then replaces the first
/// segment with it and removes the others.
fn join(base: &Path, lives: u32) -> Result<RecordSummary> {
    let joined = base.with_extension("joining");
    let file =
        File::create(&joined).with_context(|| format!("cannot create {}", joined.display()))?;
    let mut writer = write_options().create(BufWriter::new(file))?;
    let mut counts = Counts::default();
    let mut truncated = Vec::new();
    for life in 0..lives {
        let path = segment(base, life);
        let Ok(data) = std::fs::read(&path) else {
            // A recorder that died before it created its file.
            continue;
        };
        if copy_segment(&data, &mut writer, &mut counts)? {
            truncated.push(path.display().to_string());
        }
    }
    writer.finish()?;
    let file = writer
        .into_inner()
        .into_inner()
        .map_err(|e| anyhow::anyhow!("cannot write {}: {}", joined.display(), e.error()))?;
    file.sync_all()?;
    std::fs::rename(&joined, base)
        .with_context(|| format!("cannot move {} to {}", joined.display(), base.display()))?;
    for life in 1..lives {
        let _ = std::fs::remove_file(segment(base, life));
    }
    if !truncated.is_empty() {
        tracing::warn!(
            "recording: {} read up to its last closed chunk (its recorder was killed)",
            truncated.join(", ")
        );
    }
    Ok(RecordSummary {
        path: base.to_owned(),
        lives,
        ..counts.summary
    })
}

/// One segment's messages into `writer`; true if it ended early (no footer, or a chunk
/// cut short).
fn copy_segment(
    data: &[u8],
    writer: &mut mcap::Writer<BufWriter<File>>,
    counts: &mut Counts,
) -> Result<bool> {
    let options = enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic);
    let Ok(stream) = mcap::MessageStream::new_with_options(data, options) else {
        return Ok(true);
    };
    let mut seen = std::collections::BTreeSet::new();
    for message in stream {
        let Ok(message) = message else {
            return Ok(true);
        };
        let topic = &message.channel.topic;
        if message.channel.message_encoding == "cdr" {
            let first = seen.insert(topic.clone());
            counts.observe(topic, message.sequence, first);
        }
        writer.write(&message)?;
    }
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::borrow::Cow;
    use std::sync::Arc;

    /// A segment with samples `sequences` on `/t`; cut short after the first chunk's
    /// worth (no footer) when `killed`.
    fn write_segment(path: &Path, sequences: std::ops::Range<u32>, killed: bool) {
        let file = File::create(path).unwrap();
        let mut writer = write_options().create(BufWriter::new(file)).unwrap();
        let channel = Arc::new(mcap::Channel {
            id: 1,
            topic: "/t".into(),
            schema: None,
            message_encoding: "cdr".into(),
            metadata: Default::default(),
        });
        for sequence in sequences {
            let message = mcap::Message {
                channel: Arc::clone(&channel),
                sequence,
                log_time: u64::from(sequence),
                publish_time: u64::from(sequence),
                data: Cow::Owned(vec![0, 1, 0, 0, sequence as u8]),
            };
            writer.write(&message).unwrap();
        }
        writer.flush().unwrap();
        if killed {
            // What a SIGKILL leaves: the chunks flushed so far, no summary, no footer.
            let file = writer.into_inner().into_inner().unwrap();
            file.sync_all().unwrap();
        } else {
            writer.finish().unwrap();
        }
    }

    #[test]
    fn a_killed_segment_and_the_next_are_joined_and_the_gap_between_counted() {
        let dir = std::env::temp_dir().join(format!("segments-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("run.mcap");
        write_segment(&segment(&base, 0), 0..40, true);
        write_segment(&segment(&base, 1), 47..60, false);
        let killed = std::fs::read(segment(&base, 0)).unwrap();
        assert!(
            mcap::MessageStream::new(&killed).is_err()
                || mcap::MessageStream::new(&killed)
                    .unwrap()
                    .any(|m| m.is_err()),
            "a killed segment has no footer"
        );
        // Only the second life stopped cleanly and left its summary.
        std::fs::write(
            summary_file(&base, 1),
            r#"{"path":"x","messages":{},"gaps":{},"restarts":{},"cpu_s":0,"live_messages":3}"#,
        )
        .unwrap();
        let summary = finish(&base, 2).unwrap();
        assert_eq!(summary.lives, 2);
        assert_eq!(summary.messages["/t"], 53);
        assert_eq!(summary.unrecorded["/t"], 7, "47 follows 39");
        assert!(summary.gaps.is_empty(), "{:?}", summary.gaps);
        assert_eq!(summary.live_messages, 3);
        assert!(!segment(&base, 1).exists() && !summary_file(&base, 1).exists());
        let data = std::fs::read(&base).unwrap();
        let read: Vec<u32> = mcap::MessageStream::new(&data)
            .unwrap()
            .map(|m| m.unwrap().sequence)
            .collect();
        assert_eq!(read, (0..40).chain(47..60).collect::<Vec<_>>());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn one_clean_life_is_left_as_it_is() {
        let dir = std::env::temp_dir().join(format!("segments-one-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let base = dir.join("run.mcap");
        write_segment(&base, 0..5, false);
        let written = std::fs::read(&base).unwrap();
        std::fs::write(summary_file(&base, 0), r#"{"path":"run.mcap","messages":{"/t":5},"gaps":{},"restarts":{},"cpu_s":0,"live_messages":0,"lives":1}"#).unwrap();
        let summary = finish(&base, 1).unwrap();
        assert_eq!(summary.messages["/t"], 5);
        assert_eq!(std::fs::read(&base).unwrap(), written, "not rewritten");
        assert!(!summary_file(&base, 0).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
