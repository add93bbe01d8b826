//! Whole .bag files through the two readers the commands use: `strokerd model --input`
//! (read_bag_depth) and `strokerd replay` (probe_bag, then stream_bag_images into buffers sized
//! as the replay camera sizes them). The readers take a path, so each input is written to a
//! per-thread file on tmpfs (/dev/shm) first.

use crate::engine::Target;
use crate::outcome::{self, Outcome};
use std::cell::RefCell;
use std::ops::ControlFlow;
use std::path::PathBuf;
use strokerd::input::{BagImage, probe_bag, read_bag_depth, stream_bag_images};

/// The two bag targets.
pub const TARGETS: &[Target] = &[
    Target {
        name: "bag_model",
        about: "a whole .bag through read_bag_depth (strokerd model --input)",
        run: model,
        max_len: 1536 * 1024,
        structured: Some(crate::bag_fields::mutate_fields),
        seeds: bag_seeds,
    },
    Target {
        name: "bag_replay",
        about: "a whole .bag through probe_bag + stream_bag_images (strokerd replay)",
        run: replay,
        max_len: 1536 * 1024,
        structured: Some(crate::bag_fields::mutate_fields),
        seeds: bag_seeds,
    },
];

/// The librealsense-written seed bags (tests/fuzz/seeds/make_bags.py), each also rewritten with
/// its LZ4 chunks stored uncompressed: librealsense compresses every chunk, so a byte mutation of
/// the original breaks the LZ4 stream, while one of the rewrite reaches the image and
/// camera_info fields (the width-0 and 0xFFFFFFFF image headers were found only field by field
/// before these seeds).
pub fn bag_seeds() -> Vec<Vec<u8>> {
    let lz4 = [
        include_bytes!("../../seeds/bag/rs_depth_colour_8x6.bag").to_vec(),
        include_bytes!("../../seeds/bag/rs_depth_only_8x6.bag").to_vec(),
    ];
    let plain = lz4.iter().filter_map(|b| strokerd::input::uncompressed_bag(b));
    plain.chain(lz4.clone()).collect()
}

/// A thread's scratch file, removed when the thread ends (test threads) or by
/// [`remove_scratch`] (the main thread, whose thread-locals are not dropped at exit).
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

thread_local! {
    static FILE: RefCell<Option<Scratch>> = const { RefCell::new(None) };
}

/// Removes this thread's scratch file, if it made one.
pub fn remove_scratch() {
    FILE.with(|f| f.borrow_mut().take());
}

/// Writes `input` to this thread's scratch file and returns its path.
fn scratch(input: &[u8]) -> PathBuf {
    FILE.with(|f| {
        let mut f = f.borrow_mut();
        let Scratch(p) = f.get_or_insert_with(|| {
            let dir = if std::path::Path::new("/dev/shm").is_dir() {
                PathBuf::from("/dev/shm")
            } else {
                std::env::temp_dir()
            };
            let tid = format!("{:?}", std::thread::current().id()).replace(|c: char| !c.is_ascii_digit(), "");
            Scratch(dir.join(format!("strokerd-fuzz-{}-{tid}.bag", std::process::id())))
        });
        // A failed write leaves the file as it was: the reader then sees the previous input,
        // which is no crash; it is reported so a full tmpfs does not pass silently.
        if let Err(e) = std::fs::write(&p, input) {
            eprintln!("strokerd-fuzz: writing {}: {e}", p.display());
        }
        p.clone()
    })
}

fn model(input: &[u8]) -> Outcome {
    let path = scratch(input);
    // The frame index varies with the input so later frames' paths run too.
    match read_bag_depth(&path, input.len() % 3) {
        Ok(f) => outcome::ok(if f.depth_scale_from_file { "depth/scale" } else { "depth" }),
        Err(e) => outcome::err(e.code().into(), &e.to_string()),
    }
}

fn replay(input: &[u8]) -> Outcome {
    let path = scratch(input);
    let streams = match probe_bag(&path) {
        Ok(s) => s,
        Err(e) => return outcome::err(e.code().into(), &e.to_string()),
    };
    // As camera/bag_replay.rs sizes them (the intrinsics are validated to at most 8192x8192).
    let n = streams.intrinsics.width as usize * streams.intrinsics.height as usize;
    let aligned = streams.colour.as_ref().is_some_and(|c| c.intrinsics == streams.intrinsics);
    let mut depth = vec![0u16; n];
    let mut rgb = if aligned { vec![0u8; 3 * n] } else { Vec::new() };
    let (mut d, mut c) = (0usize, 0usize);
    let r = stream_bag_images(&path, &streams, &mut depth, aligned.then_some(rgb.as_mut_slice()), |img| {
        match img {
            BagImage::Depth { .. } => d += 1,
            BagImage::Colour { .. } => c += 1,
        }
        ControlFlow::Continue(())
    });
    match r {
        Ok(()) => outcome::ok(&format!("replay/{}/{}", d.min(4), c.min(4))),
        Err(e) => outcome::err(e.code().into(), &e.to_string()),
    }
}
