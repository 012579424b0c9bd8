//! The whole product path on the emulated R4F: for every estimator single-target, and for the
//! estimators that yield candidates multi-target, the standard frames numbered as a live
//! stream (gaps, a lossy frame, resets and restarts) give wire bytes identical to the host's
//! pipeline, every frame within the cycle budget, nothing over a region.

use std::sync::OnceLock;

use mdrone_core::radar::Calibration;
use mdrone_core::Method;
use mdrone_fwsim::frames::TestFrame;
use mdrone_fwsim::pipeline::{self, numbered, LOSSY_FRAME};
use mdrone_fwsim::{abi, report};

mod common;
use common::{firmware, frames};

fn multi_frames() -> &'static [TestFrame] {
    static FRAMES: OnceLock<Vec<TestFrame>> = OnceLock::new();
    FRAMES.get_or_init(|| pipeline::multi_target_frames(frames()).expect("the frames simulate"))
}

fn check(method: Method, multi_target: bool) {
    check_board(method, multi_target, None);
}

fn check_board(method: Method, multi_target: bool, calibration: Option<Calibration>) {
    let set = if multi_target {
        multi_frames()
    } else {
        frames()
    };
    let r = pipeline::run(firmware(), method, multi_target, set, calibration).unwrap();
    print!("{}", pipeline::render(std::slice::from_ref(&r), true));
    assert!(r.failures.is_empty(), "{:#?}", r.failures);
    assert!(r.over_cycle_budget.is_empty(), "{:#?}", r.over_cycle_budget);
    assert_eq!(r.parity_count(), set.len());
    assert!(r.frames.len() >= 25);
    if multi_target {
        // The four drones give several candidates, and more than one track is reported.
        assert!(r.frames.iter().map(|f| f.candidates).max().unwrap() >= 3);
        assert!(r.frames.iter().map(|f| f.reports).max().unwrap() >= 2);
    }
    // The lossy frame is reported, flagged, and its reports are the host's.
    let lossy = &r.frames[LOSSY_FRAME];
    assert!(lossy.arrival.lossy && lossy.reports >= 1 && lossy.parity);
    let mut d = mdrone_core::output::wire::Decoder::new();
    let mut flagged = 0;
    d.feed(&lossy.firmware, |rep| {
        let rep = rep.unwrap();
        assert!(rep.has(mdrone_core::output::flags::FRAME_LOSSY));
        assert!(!rep.has(mdrone_core::output::flags::ESTIMATE_VALID));
        flagged += 1;
    });
    assert_eq!(flagged, lossy.reports);
    for u in &firmware().usage {
        assert!(u.used <= u.region.size, "{}", u.region.name);
    }
}

#[test]
fn the_standard_frames_arrive_with_gaps_a_lossy_frame_resets_and_restarts() {
    let a = numbered(frames());
    assert!(a.iter().filter(|x| x.lossy).count() == 1);
    assert!(a.windows(2).any(|w| w[1].number > w[0].number + 1), "a gap");
    assert!(
        a.windows(2)
            .any(|w| w[1].number <= w[0].number && !w[1].reset_before),
        "a restart without a reset"
    );
    assert!(a.iter().filter(|x| x.reset_before).count() >= 3);
}

#[test]
fn the_product_image_has_no_test_entries() {
    let fw = firmware();
    for s in [
        "mdrone_check_fft",
        "mdrone_check_dot",
        abi::multitrack::ENTRY,
    ] {
        assert!(fw.symbol(s).is_err(), "{s} is in the product image");
    }
    let free = abi::TCMA.size - fw.used(abi::TCMA);
    assert!(free >= 32 * 1024, "TCMA free {free} B");
}

#[test]
fn pointcloud_path_single_target() {
    check(Method::PointCloud, false);
}
#[test]
fn fft2d_path_single_target() {
    check(Method::Fft2d, false);
}
#[test]
fn fft3d_path_single_target() {
    check(Method::Fft3d, false);
}
#[test]
fn music2d_path_single_target() {
    check(Method::Music2d, false);
}
#[test]
fn music3d_path_single_target() {
    check(Method::Music3d, false);
}
#[test]
fn net_path_single_target() {
    check(Method::Net, false);
}
#[test]
fn learned_path_single_target() {
    check(Method::Learned, false);
}
#[test]
fn pointcloud_path_multi_target() {
    check(Method::PointCloud, true);
}
#[test]
fn fft3d_path_multi_target() {
    check(Method::Fft3d, true);
}
#[test]
fn learned_path_multi_target() {
    check(Method::Learned, true);
}

/// On a calibrated board (channel corrections in the range stage, the range bias in every
/// estimate) the paths closest to the budget stay identical to the host and inside it.
#[test]
fn calibrated_paths_of_the_estimators_nearest_the_budget() {
    let cal = report::example_board_calibration().unwrap();
    for (method, multi_target) in [
        (Method::Fft3d, false),
        (Method::Net, false),
        (Method::Learned, false),
        (Method::Learned, true),
    ] {
        check_board(method, multi_target, Some(cal));
    }
}
