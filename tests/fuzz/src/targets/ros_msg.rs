//! The .bag reader's per-message decoders (input/ros_msg.rs, and bag_image.rs's copy of an
//! image's pixels), through strokerd's hidden `fuzz_entry`; seeded with the messages of the
//! librealsense seed bags.

use crate::engine::Target;
use crate::outcome;
use crate::seeds::seed_bag_messages;
use strokerd::fuzz_entry;

/// The four message decoders.
pub const TARGETS: &[Target] = &[
    Target {
        name: "ros_image",
        about: "sensor_msgs/Image decode, then its pixels copied as depth or colour",
        run: |b| match fuzz_entry::image(b) {
            Ok(true) => outcome::ok("copied"),
            Ok(false) => outcome::ok("too large to copy"),
            Err(e) => outcome::err(0, &e),
        },
        // Large enough for the shared recording's 640x480 frames as seeds in long runs.
        max_len: 1024 * 1024,
        structured: None,
        seeds: || seed_bag_messages("sensor_msgs/Image"),
    },
    Target {
        name: "ros_camera_info",
        about: "sensor_msgs/CameraInfo decode",
        run: |b| outcome::of_string(&fuzz_entry::camera_info(b), "ok"),
        max_len: 4096,
        structured: None,
        seeds: || seed_bag_messages("sensor_msgs/CameraInfo"),
    },
    Target {
        name: "ros_key_value",
        about: "diagnostic_msgs/KeyValue decode",
        run: |b| outcome::of_string(&fuzz_entry::key_value(b), "ok"),
        max_len: 1024,
        structured: None,
        seeds: || seed_bag_messages("diagnostic_msgs/KeyValue"),
    },
    Target {
        name: "ros_float32",
        about: "std_msgs/Float32 decode",
        run: |b| outcome::of_string(&fuzz_entry::float32(b), "ok"),
        max_len: 64,
        structured: None,
        seeds: || seed_bag_messages("std_msgs/Float32"),
    },
];
