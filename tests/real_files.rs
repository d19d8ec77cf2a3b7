//! BVH files written by other programs (`tests/data/real/`, see its README): each loads, its
//! joints and frames are the ones its header states, and its export loads again with the same
//! skeleton, frames and poses.

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::path::PathBuf;

use repertoire::motion::bvh;
use repertoire::motion::rotation::rotation_angle_between;

/// Every `.bvh` of `tests/data/real`, sorted.
fn real_files() -> Vec<PathBuf> {
    let dir = common::data("real");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "bvh"))
        .collect();
    files.sort();
    files
}

/// The `Frames:` count a file's header states.
fn stated_frames(text: &str) -> usize {
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("Frames:"))
        .unwrap();
    line.trim()["Frames:".len()..].trim().parse().unwrap()
}

#[test]
fn every_file_of_other_tools_loads_and_its_export_loads_again() {
    let files = real_files();
    assert_eq!(files.len(), 6, "{files:?}");
    let tmp = common::scratch("real-files");
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(path).unwrap();
        let loaded = bvh::load(path).unwrap_or_else(|e| panic!("{e}"));
        let motion = &loaded.motion;
        assert!(loaded.warnings.is_empty(), "{name}: {:?}", loaded.warnings);
        assert_eq!(motion.len_frames(), stated_frames(&text), "{name}");
        let joints = text
            .lines()
            .filter(|l| {
                let l = l.trim_start();
                l.starts_with("ROOT") || l.starts_with("JOINT")
            })
            .count();
        assert_eq!(motion.skeleton().len(), joints, "{name}");

        let out = tmp.path().join(&name);
        bvh::save(motion, &out).unwrap();
        let back = bvh::load(&out).unwrap_or_else(|e| panic!("{name} exported: {e}"));
        assert!(back.warnings.is_empty(), "{name}: {:?}", back.warnings);
        let back = back.motion;
        assert_eq!(back.len_frames(), motion.len_frames(), "{name}");
        assert_eq!(back.skeleton().len(), motion.skeleton().len(), "{name}");
        let mut worst_deg: f64 = 0.0;
        let mut worst_pos: f64 = 0.0;
        for (a, b) in motion.poses().iter().zip(back.poses()) {
            for (qa, qb) in a.rotations.iter().zip(&b.rotations) {
                worst_deg = worst_deg.max(rotation_angle_between(*qa, *qb).to_degrees());
            }
            for (ta, tb) in a.translations.iter().zip(&b.translations) {
                // Six decimals, relative to the size of the value.
                let scale = ta.abs().max_element().max(1.0);
                worst_pos = worst_pos.max((*ta - *tb).abs().max_element() / scale);
            }
        }
        eprintln!(
            "{name}: {} joints, {} frames, round trip {worst_deg:.1e} deg, {worst_pos:.1e} relative",
            motion.skeleton().len(),
            motion.len_frames()
        );
        assert!(worst_deg < 1e-3, "{name}: {worst_deg} degrees");
        assert!(worst_pos < 1e-5, "{name}: {worst_pos}");
    }
    tmp.close().unwrap();
}
