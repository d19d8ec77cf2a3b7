//! Round trips of real captures through the BVH writer and loader.

// Test-only code: helpers outside `#[test]` functions may unwrap too.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;

use glam::DQuat;
use repertoire::motion::rotation::{quat_from_channels, rotation_angle_between};
use repertoire::motion::{ChannelKind, Motion, bvh};

/// The raw numbers of every MOTION row, read independently of the loader.
fn raw_rows(path: &Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    for line in lines.by_ref() {
        if line.trim().starts_with("Frame Time") {
            break;
        }
    }
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|t| t.parse().unwrap()).collect())
        .collect()
}

/// Max rotation error (degrees) and max translation error between two motions with the same
/// skeleton.
fn compare(a: &Motion, b: &Motion) -> (f64, f64) {
    assert_eq!(a.len_frames(), b.len_frames());
    let (mut rot, mut pos) = (0f64, 0f64);
    for (pa, pb) in a.poses().iter().zip(b.poses()) {
        for j in 0..a.skeleton().len() {
            rot = rot.max(rotation_angle_between(pa.rotations[j], pb.rotations[j]).to_degrees());
            pos = pos.max(
                (pa.translations[j] - pb.translations[j])
                    .abs()
                    .max_element(),
            );
        }
    }
    (rot, pos)
}

/// Max rotation error (degrees) and translation error of `m` against the raw file numbers.
fn compare_raw(m: &Motion, raw: &[Vec<f64>]) -> (f64, f64) {
    assert_eq!(m.len_frames(), raw.len());
    let (mut rot, mut pos) = (0f64, 0f64);
    for (pose, row) in m.poses().iter().zip(raw) {
        let mut k = 0;
        for (j, joint) in m.skeleton().joints().iter().enumerate() {
            let mut axes = Vec::new();
            let mut angles = Vec::new();
            let mut translation = joint.offset;
            for c in &joint.channels {
                match c.kind {
                    ChannelKind::Rotation => {
                        axes.push(c.axis);
                        angles.push(row[k].to_radians());
                    }
                    ChannelKind::Position => translation[c.axis.index()] = row[k],
                }
                k += 1;
            }
            let q: DQuat = quat_from_channels(&axes, &angles);
            rot = rot.max(rotation_angle_between(q, pose.rotations[j]).to_degrees());
            pos = pos.max((translation - pose.translations[j]).abs().max_element());
        }
        assert_eq!(k, row.len());
    }
    (rot, pos)
}

fn round_trip(path: &Path, expect_joints: usize) {
    let loaded = bvh::load(path).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let original = loaded.motion;
    assert_eq!(original.skeleton().len(), expect_joints);
    let mut buffer = Vec::new();
    bvh::write(&original, &mut buffer).unwrap();
    let again = bvh::parse(&buffer, "exported.bvh").unwrap();
    assert!(again.warnings.is_empty(), "{:?}", again.warnings);
    let again = again.motion;

    // Same hierarchy, channel order and frame time.
    assert_eq!(original.frame_time_secs(), again.frame_time_secs());
    let (sa, sb) = (original.skeleton(), again.skeleton());
    assert_eq!(sa.len(), sb.len());
    for (ja, jb) in sa.joints().iter().zip(sb.joints()) {
        assert_eq!(ja.name, jb.name);
        assert_eq!(ja.parent, jb.parent);
        assert_eq!(ja.channels, jb.channels);
        assert!((ja.offset - jb.offset).abs().max_element() < 1e-6);
        match (ja.end_site, jb.end_site) {
            (None, None) => {}
            (Some(a), Some(b)) => assert!((a - b).abs().max_element() < 1e-6),
            other => panic!("end sites differ: {other:?}"),
        }
    }

    let (rot, pos) = compare(&original, &again);
    let raw = raw_rows(path);
    let (raw_rot_orig, raw_pos_orig) = compare_raw(&original, &raw);
    let (raw_rot, raw_pos) = compare_raw(&again, &raw);
    eprintln!(
        "{}: loaded vs re-parsed: {rot:.3e} deg, {pos:.3e} units; \
         raw vs loaded: {raw_rot_orig:.3e} deg, {raw_pos_orig:.3e}; \
         raw vs exported: {raw_rot:.3e} deg, {raw_pos:.3e} units",
        path.display()
    );
    assert!(rot < 1e-4, "rotation error {rot} degrees");
    assert!(pos < 1e-4, "position error {pos}");
    assert!(
        raw_rot < 1e-4,
        "rotation error against the raw file {raw_rot} degrees"
    );
    assert!(
        raw_pos < 1e-4,
        "position error against the raw file {raw_pos}"
    );
}

#[test]
fn cmu_86_01_round_trips() {
    round_trip(&common::data(common::CMU_86_01), 31);
}

#[test]
fn bandai_six_channel_file_round_trips() {
    let test = "bandai_six_channel_file_round_trips";
    if let Some(path) = common::bandai(common::BANDAI_KICK, test) {
        round_trip(&path, 22);
    }
}

fn small_motion() -> Motion {
    let text = std::fs::read_to_string(common::data(common::CMU_86_01)).unwrap();
    let cut: Vec<&str> = text.lines().collect();
    let motion_at = cut.iter().position(|l| l.trim() == "MOTION").unwrap();
    let mut small = cut[..motion_at + 3].join("\n");
    small.push('\n');
    small.push_str(&cut[motion_at + 3..motion_at + 8].join("\n"));
    bvh::parse(small.as_bytes(), "small.bvh").unwrap().motion
}

#[test]
fn save_into_a_missing_directory_fails_and_leaves_nothing() {
    let tmp = common::scratch("bvh-missing");
    let dir = tmp.path().to_path_buf();
    let target = dir.join("no-such-dir").join("out.bvh");
    let err = bvh::save(&small_motion(), &target).unwrap_err();
    assert!(err.to_string().contains("out.bvh"), "{err}");
    assert!(!dir.join("no-such-dir").exists());
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn save_replaces_an_existing_file_atomically() {
    let tmp = common::scratch("bvh-replace");
    let dir = tmp.path().to_path_buf();
    let target = dir.join("out.bvh");
    std::fs::write(&target, "old contents").unwrap();
    let motion = small_motion();
    bvh::save(&motion, &target).unwrap();
    let entries: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(entries, ["out.bvh"], "temporary files left behind");
    let back = bvh::load(&target).unwrap().motion;
    assert_eq!(back.len_frames(), motion.len_frames());
    let (rot, pos) = compare(&motion, &back);
    assert!(rot < 1e-4 && pos < 1e-4, "{rot} {pos}");
}

#[test]
fn save_to_a_directory_path_fails_without_clobbering() {
    let tmp = common::scratch("bvh-dirtarget");
    let dir = tmp.path().to_path_buf();
    let target = dir.join("taken");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("keep.txt"), "keep").unwrap();
    assert!(bvh::save(&small_motion(), &target).is_err());
    assert_eq!(
        std::fs::read_to_string(target.join("keep.txt")).unwrap(),
        "keep"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// Loads every `.bvh` in `folder`: each without warnings, with frames. Returns how many.
fn load_all(folder: &std::path::Path) -> usize {
    let entries = std::fs::read_dir(folder).unwrap_or_else(|e| panic!("{}: {e}", folder.display()));
    let mut count = 0;
    for entry in entries {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "bvh") {
            let loaded = bvh::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
            assert!(loaded.motion.len_frames() > 0);
            count += 1;
        }
    }
    count
}

#[test]
fn every_test_capture_loads_without_warnings() {
    let root = common::data_dir();
    let count: usize = ["cmu86", "cmu_exercise", "unlabelled"]
        .iter()
        .map(|f| load_all(&root.join(f)))
        .sum();
    assert_eq!(count, 6, "the six CMU captures of tests/data");
}

#[test]
fn every_bandai_clip_loads_without_warnings() {
    let test = "every_bandai_clip_loads_without_warnings";
    if common::bandai(common::BANDAI_KICK, test).is_some() {
        let dir = common::bandai_dir().expect("bandai() found it");
        assert_eq!(load_all(&dir), 19);
    }
}
