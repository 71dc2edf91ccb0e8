//! `recover`: an unfinished or damaged bag (a killed recorder's
//! `X.mcap.partial`, a partial copy) → a finished bag with every complete
//! message before the damage, and a new summary, indexes and rosbag2
//! metadata (as `mcap recover` and `ros2 bag reindex` do).
//!
//! Messages are copied byte for byte with their channels (schema text,
//! QoS and type-hash metadata), sequence numbers and times, in log-time
//! order; topics of any type are kept. The output goes to `OUT.partial`
//! and is renamed when complete.

use std::collections::HashMap;
use std::path::Path;

use super::output::PartialFile;
use super::OfflineError;
use crate::bag::{BagError, BagReader, BagSummary, BagWriter, WriterOptions};

/// What `recover` did.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoverSummary {
    /// The finished bag written.
    pub bag: BagSummary,
    /// Whether the input was already finished (then this was a plain copy).
    pub was_finished: bool,
    /// Why reading stopped before the end of the file (the lost tail), if
    /// it did: an unfinished end or damage, with its byte offset.
    pub stopped: Option<String>,
    /// Bytes of the input after the last complete record (lost).
    pub lost_bytes: u64,
}

/// Copies every complete message of `input` into a finished bag `output`.
pub fn recover_bag(input: &Path, output: &Path) -> Result<RecoverSummary, OfflineError> {
    let reader = BagReader::open(input)?;
    let file_len = std::fs::metadata(reader.path())
        .map(|m| m.len())
        .unwrap_or(0);
    if std::fs::canonicalize(output).ok() == std::fs::canonicalize(reader.path()).ok()
        && output.exists()
    {
        return Err(OfflineError::Input(format!(
            "recover would overwrite its input {}; give another -o",
            output.display()
        )));
    }
    // Not `OUT.partial`: that is the usual input (`recover X.mcap.partial -o
    // X.mcap`), so write `OUT.recovering.partial` and rename at the end.
    let final_name = PartialFile::new(output)?.target_name();
    let part = PartialFile::new(output.with_file_name(format!("{final_name}.recovering")))?;
    let wopts = WriterOptions {
        recorded_name: Some(final_name),
        ..WriterOptions::deterministic()
    };
    let mut w = BagWriter::create_with(part.path(), wopts)?;
    let mut ids: HashMap<u16, u16> = HashMap::new();
    let mut stopped = None;
    let mut lost_bytes = 0;
    let mut msgs = reader.messages().tolerate_unfinished();
    for m in msgs.by_ref() {
        let m = match m {
            Ok(m) => m,
            Err(e @ (BagError::Truncated { .. } | BagError::Corrupt { .. })) => {
                if let BagError::Truncated { offset, .. } | BagError::Corrupt { offset, .. } = &e {
                    lost_bytes = file_len.saturating_sub(*offset);
                }
                stopped = Some(e.to_string());
                break;
            }
            Err(e) => return Err(e.into()),
        };
        let id = match ids.get(&m.channel.id) {
            Some(id) => *id,
            None => {
                let id = w.add_raw_channel(&m.channel)?;
                ids.insert(m.channel.id, id);
                id
            }
        };
        w.write_raw(id, m.sequence, m.log_time_ns, m.publish_time_ns, &m.data)?;
    }
    if let Some(end) = msgs.unfinished_end() {
        lost_bytes = file_len.saturating_sub(end.offset);
        stopped = Some(format!("unfinished at byte {}: {}", end.offset, end.detail));
    }
    let bag = w.finish()?;
    let done = part.commit()?;
    std::fs::rename(&done, output).map_err(|source| OfflineError::Io {
        path: output.to_path_buf(),
        what: "cannot rename the recovered bag to its final name",
        source,
    })?;
    Ok(RecoverSummary {
        bag,
        was_finished: reader.is_finished(),
        stopped,
        lost_bytes,
    })
}
