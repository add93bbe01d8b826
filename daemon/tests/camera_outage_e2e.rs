//! A camera outage during the approach, end to end: the simulated camera delivers no frame for
//! 2 s (`[sim] camera_outage`) while the robot moves towards the back. The interlock stops the
//! robot (the sample goes stale, the camera is lost), and once frames come again the tracker
//! finds the back again although the head camera moved meanwhile: the operator's re-arm is
//! accepted and a whole stroke follows.

mod common_run;

use common_run::*;

const DT: f64 = 0.01;

#[test]
fn tracking_comes_back_after_a_camera_outage_mid_approach_and_rearm_resumes() {
    let dir = temp_dir("cam-outage");
    // 5 s after start-up: the auto-start's approach began ~0.6 s after it and takes ~8 s.
    let cfg = sim_config(&dir, &[("sim", "camera_outage = [5.0, 2.0]")]);
    let run = outage_then_rearm(&dir, &cfg, |telemetry| {
        let tripped = poll_until(40.0, || (daemon_status(telemetry)["interlock"] == "tripped").then_some(()));
        assert!(tripped.is_some(), "the camera outage never tripped the interlock");
        // Frames again (the outage lasts 2 s from the first lost frame).
        let back = poll_until(20.0, || {
            let s = daemon_status(telemetry);
            (s["failing"].as_array().is_some_and(|f| !f.iter().any(|n| n == "camera_lost"))).then_some(())
        });
        assert!(back.is_some(), "the camera never came back");
    });
    assert_recovered_stroke(&run, &[3, 12], DT);
}
