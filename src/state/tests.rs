// Lists of iteration ranges with one range are what these tests mean (clippy takes
// `[0..2]` for a mistaken array of the range's values).
#![allow(clippy::single_range_in_vec_init)]

use super::*;
use crate::camera::Projection;
use crate::render::{Budget, Control};
use crate::request::{Hooks, RenderRequest};
use crate::scene::{CameraSettings, Scene, SceneSpec};
use crate::transport::observer::NoObserver;
use crate::transport::{Algorithm, Settings};

fn scene() -> Scene {
    let cam = CameraSettings {
        width: 10,
        height: 8,
        projection: Projection::Perspective,
    };
    SceneSpec::parse("smallvcm-1").unwrap().build(cam).unwrap()
}

/// Renders global iterations `first..end` (continuing `from`), stopping after `stop_at`
/// iterations in the sums if given; returns the state.
fn run(
    scene: &Scene,
    a: Algorithm,
    settings: &Settings,
    first: u64,
    end: u64,
    from: Option<State>,
    stop_at: Option<u64>,
) -> State {
    let fp = Fingerprint::of(scene, a, settings);
    let acc = from.map(|s| {
        assert_eq!(s.fingerprint, fp);
        assert_eq!(
            s.resume_point(first).unwrap(),
            first + s.accumulator().iterations()
        );
        s.into_accumulator()
    });
    let control = Control::new();
    let c = control.clone();
    let mut request =
        RenderRequest::of(a, settings.clone(), Budget::Iterations(end - first)).starting_at(first);
    request.accumulator = acc;
    let mut stop = |p: &crate::render::Progress| {
        if Some(p.iterations) == stop_at {
            c.request_stop();
        }
    };
    let hooks = Hooks {
        control,
        progress: Some(&mut stop),
        observer: &NoObserver,
    };
    let r = request.run(scene, hooks).unwrap();
    State::new(fp, vec![first..r.next_iteration], r.accumulator).unwrap()
}

/// Through the bytes of a state file, and back.
fn round_trip(s: &State) -> State {
    State::from_bytes(&s.to_bytes()).unwrap()
}

/// Interrupted, stored, resumed, interrupted again, stored and finished: the same image
/// as the uninterrupted render, bit for bit, for pt, bpt, vcm and the memory-efficient
/// VCM (whose restart re-traces the previous iteration's light pass).
#[test]
fn interrupted_and_resumed_renders_equal_the_uninterrupted_one() {
    let scene = scene();
    let me = Settings {
        memory_efficient: true,
        ..Settings::default()
    };
    let cases = [
        (Algorithm::PathTracing, Settings::default()),
        (Algorithm::Bpt, Settings::default()),
        (Algorithm::Vcm, Settings::default()),
        (Algorithm::Vcm, me),
    ];
    for (a, settings) in cases {
        let whole = run(&scene, a, &settings, 0, 7, None, None);
        let one = round_trip(&run(&scene, a, &settings, 0, 7, None, Some(2)));
        assert_eq!(one.ranges(), &[0..2]);
        let two = round_trip(&run(&scene, a, &settings, 0, 7, Some(one), Some(5)));
        assert_eq!(two.next_iteration(), 5);
        let done = run(&scene, a, &settings, 0, 7, Some(two), None);
        assert_eq!(done.ranges(), &[0..7]);
        assert_eq!(
            done.accumulator().image(),
            whole.accumulator().image(),
            "{a:?} memory-efficient {}",
            settings.memory_efficient
        );
        assert_eq!(done, whole, "{a:?}: the sums themselves");
    }
}

/// Parts merged in any order equal the whole; overlaps are refused, gaps reported, merged
/// states merge again.
#[test]
fn merged_parts_equal_the_whole_render() {
    let scene = scene();
    let s = Settings::default();
    let a = Algorithm::Vcm;
    let whole = run(&scene, a, &s, 0, 9, None, None);
    let parts: Vec<State> = (0..3)
        .map(|k| {
            let r = part_range(9, k, 3).unwrap();
            run(&scene, a, &s, r.start, r.end, None, None)
        })
        .collect();
    let names: Vec<String> = (0..3).map(|k| format!("part {k}")).collect();
    let m = merge(&parts, &names).unwrap();
    assert!(m.gaps.is_empty());
    assert_eq!(m.state.ranges(), &[0..9]);
    assert_eq!(m.state.accumulator().image(), whole.accumulator().image());
    let shuffled = [parts[2].clone(), parts[0].clone(), parts[1].clone()];
    let m2 = merge(&shuffled, &names).unwrap();
    assert_eq!(m2.state.accumulator().image(), whole.accumulator().image());
    // Merged again: (0, 2) then 1.
    let m02 = merge(&[parts[0].clone(), parts[2].clone()], &names).unwrap();
    assert_eq!(m02.gaps, [3..6]);
    assert_eq!(m02.state.ranges(), &[0..3, 6..9]);
    assert!(m02.state.resume_point(0).is_err());
    let again = merge(&[round_trip(&m02.state), parts[1].clone()], &names).unwrap();
    assert_eq!(
        again.state.accumulator().image(),
        whole.accumulator().image()
    );
    // Overlap.
    let e = merge(&[parts[0].clone(), whole.clone()], &names).unwrap_err();
    assert!(e.contains("overlap"), "{e}");
    // Another fingerprint.
    let other = run(&scene, a, &Settings { seed: 3, ..s }, 3, 6, None, None);
    let e = merge(&[parts[0].clone(), other], &names).unwrap_err();
    assert!(e.contains("seed"), "{e}");
}

/// Every way a state file can be broken is a clean error.
#[test]
fn broken_state_files_are_refused_with_clean_errors() {
    let scene = scene();
    let s = run(
        &scene,
        Algorithm::PathTracing,
        &Settings::default(),
        0,
        2,
        None,
        None,
    );
    let good = s.to_bytes();
    assert_eq!(State::from_bytes(&good).unwrap(), s);
    let err = |b: &[u8]| State::from_bytes(b).unwrap_err();
    // Truncated anywhere.
    for n in [0, 5, 8, 20, 47, 60, good.len() / 2, good.len() - 1] {
        let e = err(&good[..n]);
        assert!(e.contains("truncated") || e.contains("magic"), "{n}: {e}");
    }
    // Oversized.
    let mut long = good.clone();
    long.extend_from_slice(&[0; 17]);
    assert!(err(&long).contains("17 bytes after the end"));
    // Corrupted: one bit anywhere after the header's sizes.
    for at in [
        HEADER_BYTES + 3,
        good.len() / 2,
        good.len() - 40,
        good.len() - 1,
    ] {
        let mut bad = good.clone();
        bad[at] ^= 0x10;
        assert!(err(&bad).contains("checksum"), "{at}");
    }
    // Wrong magic and version.
    let mut bad = good.clone();
    bad[0] = b'X';
    assert!(err(&bad).contains("magic"));
    let mut bad = good.clone();
    bad[8] = 9;
    assert!(err(&bad).contains("version 9"));
    // Hostile sizes: refused before anything is allocated.
    let with = |at: usize, v: u32| {
        let mut b = good.clone();
        b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        err(&b)
    };
    assert!(with(12, u32::MAX).contains("pixels"));
    assert!(with(12, 0).contains("pixels"));
    assert!(with(36, u32::MAX).contains("ranges"));
    assert!(with(40, 1).contains("channels"));
    // More channel headers than there are: the data read as headers fails their limits.
    let e = with(40, 60);
    assert!(e.contains("truncated") || e.contains("channel"), "{e}");
    assert!(with(44, u32::MAX).contains("fingerprint"));
    // A width that fits the limits but not the file.
    assert!(with(12, 1 << 13).contains("truncated"));
}

/// Every channel of the accumulator travels, not only the radiance sums (AOVs added with
/// `add_channel`), and merges.
#[test]
fn every_channel_travels_and_merges() {
    let scene = scene();
    let mut s = run(
        &scene,
        Algorithm::PathTracing,
        &Settings::default(),
        0,
        2,
        None,
        None,
    );
    let mut acc = s.accumulator().clone();
    acc.add_channel("albedo", 3);
    acc.add_channel("depth", 1);
    for (i, v) in acc
        .channel_mut("depth")
        .unwrap()
        .data
        .iter_mut()
        .enumerate()
    {
        v.add(i as f64 * 0.25);
        v.add(1e-20);
    }
    s = State::new(s.fingerprint.clone(), vec![0..2], acc).unwrap();
    let back = round_trip(&s);
    assert_eq!(back, s);
    let depth = back.accumulator().channel("depth").unwrap();
    assert_eq!(
        (depth.components, depth.data[3].hi, depth.data[3].lo),
        (1, 0.75, 1e-20)
    );
    let mut other = s.accumulator().clone();
    other.merge(&Accumulator::new(1, 1)).unwrap_err();
    let later = State::new(s.fingerprint.clone(), vec![5..7], other).unwrap();
    let m = merge(&[later, s], &["later".into(), "first".into()]).unwrap();
    assert_eq!(m.gaps, [2..5]);
    assert_eq!(m.state.accumulator().channels().len(), 4);
}
