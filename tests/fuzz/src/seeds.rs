//! Seeds cut out of recordings: single ROS messages by type for the per-message decoders, from
//! the committed librealsense seed bags and, for long runs, from the shared D435 recording
//! (read from where it lies, never copied into the repository).

use rosbag::{ChunkRecord, MessageRecord, RosBag};
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// Up to `limit` messages of each connection type in `bag` (raw message bytes), by type name.
pub fn messages_by_type(bag: &Path, limit: usize) -> Result<HashMap<String, Vec<Vec<u8>>>, String> {
    let b = RosBag::new(bag).map_err(|e| format!("{}: {e}", bag.display()))?;
    let mut types = HashMap::new();
    let mut out: HashMap<String, Vec<Vec<u8>>> = HashMap::new();
    for record in b.chunk_records() {
        let ChunkRecord::Chunk(chunk) = record.map_err(|e| format!("{}: {e}", bag.display()))? else {
            continue;
        };
        for msg in chunk.messages() {
            match msg.map_err(|e| format!("{}: {e}", bag.display()))? {
                MessageRecord::Connection(c) => {
                    types.insert(c.id, c.tp.to_string());
                }
                MessageRecord::MessageData(m) => {
                    if let Some(tp) = types.get(&m.conn_id) {
                        let v = out.entry(tp.clone()).or_default();
                        if v.len() < limit && !v.iter().any(|x| x == m.data) {
                            v.push(m.data.to_vec());
                        }
                    }
                }
            }
        }
    }
    Ok(out)
}

/// The messages of type `tp` in the committed seed bags (written to a temp file to be read).
///
/// Each call writes its own files: the reader memory-maps them, and test threads gather their
/// seeds at the same time, so a shared name let one thread truncate a file another had mapped
/// (SIGBUS in CI).
pub fn seed_bag_messages(tp: &str) -> Vec<Vec<u8>> {
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let call = CALLS.fetch_add(1, Ordering::Relaxed);
    let mut all = Vec::new();
    for (k, bytes) in crate::targets::bag::bag_seeds().iter().enumerate() {
        let name = format!("strokerd-fuzz-seed-{}-{call}-{k}.bag", std::process::id());
        let p = std::env::temp_dir().join(name);
        if std::fs::write(&p, bytes).is_ok()
            && let Ok(m) = messages_by_type(&p, 8)
        {
            all.extend(m.get(tp).cloned().unwrap_or_default());
        }
        let _ = std::fs::remove_file(&p);
    }
    all
}

/// Extra seeds for `target` from a recording on disk (the shared D435 file): the whole file for
/// the bag targets, its messages of the decoder's type for the per-message ones.
pub fn from_recording(target: &str, bag: &Path) -> Result<Vec<Vec<u8>>, String> {
    let tp = match target {
        "bag_model" | "bag_replay" => {
            return std::fs::read(bag).map(|b| vec![b]).map_err(|e| format!("{}: {e}", bag.display()));
        }
        "ros_image" => "sensor_msgs/Image",
        "ros_camera_info" => "sensor_msgs/CameraInfo",
        "ros_key_value" => "diagnostic_msgs/KeyValue",
        "ros_float32" => "std_msgs/Float32",
        _ => return Ok(Vec::new()),
    };
    Ok(messages_by_type(bag, 8)?.remove(tp).unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::seed_bag_messages;

    /// Test threads gather seeds at once; with one file name per process a thread's mapped
    /// bag was truncated under it by another (SIGBUS). Every thread must read the same seeds.
    #[test]
    fn concurrent_seed_gathering_reads_whole_files() {
        let want = seed_bag_messages("sensor_msgs/CameraInfo");
        assert!(!want.is_empty(), "the seed bags have camera_info messages");
        let threads: Vec<_> = (0..8)
            .map(|_| {
                std::thread::spawn(|| {
                    (0..25).map(|_| seed_bag_messages("sensor_msgs/CameraInfo")).collect::<Vec<_>>()
                })
            })
            .collect();
        for t in threads {
            for got in t.join().expect("no thread died") {
                assert_eq!(got, want);
            }
        }
    }
}
