//! A quick look at the synthetic sample capture without a window: prints the schedule, a few
//! frames of feet, hands and head positions, foot slip and drift per block and the estimated BVH
//! size, and draws stick-figure contact sheets (front and side view, a few frames per movement) and
//! the root's path as PPM images.
//!
//! `cargo run --example synth_preview -- [seed] [output folder]` (defaults: 1, `target/synth_preview`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use glam::{DQuat, DVec3};
use repertoire::motion::rotation::euler_from_quat;
use repertoire::motion::synth::{SynthCapture, SynthParams, generate};
use repertoire::motion::{ChannelKind, Motion};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let seed = match args.next() {
        Some(s) => s.parse().context("the seed must be an unsigned integer")?,
        None => 1,
    };
    let out = PathBuf::from(args.next().unwrap_or_else(|| "target/synth_preview".into()));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let capture = generate(&SynthParams {
        seed,
        ..SynthParams::default()
    })?;
    let motion = &capture.motion;
    println!(
        "{} joints, {} frames at {} fps = {:.1} s, estimated BVH size {:.2} MB",
        motion.skeleton().len(),
        motion.len_frames(),
        motion.fps(),
        motion.duration_secs(),
        estimated_bvh_bytes(motion) as f64 / 1e6
    );
    print_blocks(&capture);
    print_frames(motion);
    for (label, first) in first_blocks(&capture) {
        let (start, end) = (capture.labels[first].0, capture.labels[first].1);
        let path = out.join(format!("{label}.ppm"));
        contact_sheet(motion, start, end, &path)?;
        println!("wrote {}", path.display());
    }
    let path = out.join("path.ppm");
    path_image(&capture, &path)?;
    println!("wrote {}", path.display());
    Ok(())
}

/// The bytes of the MOTION block with 6 decimals and one space between values, plus a rough
/// allowance for the hierarchy.
fn estimated_bvh_bytes(motion: &Motion) -> usize {
    let skeleton = motion.skeleton();
    let mut bytes = 4000;
    let mut line = String::new();
    for pose in motion.poses() {
        line.clear();
        for (i, joint) in skeleton.joints().iter().enumerate() {
            let axes = joint.rotation_axes();
            let order = [axes[0], axes[1], axes[2]];
            let angles = euler_from_quat(order, pose.rotations[i]);
            let mut next_rotation = 0;
            for channel in &joint.channels {
                let value = match channel.kind {
                    ChannelKind::Position => pose.translations[i][channel.axis.index()],
                    ChannelKind::Rotation => {
                        next_rotation += 1;
                        angles[next_rotation - 1].to_degrees()
                    }
                };
                let _ = write!(line, "{value:.6} ");
            }
        }
        bytes += line.len();
    }
    bytes
}

/// The index of the first block of every label, in order of appearance.
fn first_blocks(capture: &SynthCapture) -> Vec<(String, usize)> {
    let mut out: Vec<(String, usize)> = Vec::new();
    for (k, (_, _, label)) in capture.labels.iter().enumerate() {
        if !out.iter().any(|(l, _)| l == label) {
            out.push((label.clone(), k));
        }
    }
    out
}

const FEET: [&str; 4] = ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"];

/// The schedule with each block's root travel, heading change and foot slip.
fn print_blocks(capture: &SynthCapture) {
    let motion = &capture.motion;
    let skeleton = motion.skeleton();
    let fps = motion.fps();
    let toes: Vec<usize> = FEET.iter().filter_map(|n| skeleton.find(n)).collect();
    println!("block  start    end  secs  label          travel  turn°   slip(units/s on ground)");
    for (k, (start, end, label)) in capture.labels.iter().enumerate() {
        let a = motion.poses()[*start].translations[0];
        let b = motion.poses()[end - 1].translations[0];
        let travel = DVec3::new(b.x - a.x, 0.0, b.z - a.z).length();
        let turn = heading(motion.poses()[end - 1].rotations[0])
            - heading(motion.poses()[*start].rotations[0]);
        let mut slip = 0.0;
        let mut n = 0;
        for f in *start..end - 1 {
            let p0 = motion.poses()[f].world_positions(skeleton);
            let p1 = motion.poses()[f + 1].world_positions(skeleton);
            for &t in &toes {
                if p0[t].y < 0.3 && p1[t].y < 0.3 {
                    let d = p1[t] - p0[t];
                    slip += DVec3::new(d.x, 0.0, d.z).length() * fps;
                    n += 1;
                }
            }
        }
        let slip = if n > 0 { slip / n as f64 } else { 0.0 };
        println!(
            "{k:5} {start:6} {end:6} {:5.1}  {label:13} {travel:7.1} {:6.0}   {slip:.2}",
            (end - start) as f64 / fps,
            wrap(turn).to_degrees(),
        );
    }
}

/// Feet, hands and head for a few frames of each block.
fn print_frames(motion: &Motion) {
    let skeleton = motion.skeleton();
    let names = [
        "Hips",
        "LeftToeBase",
        "RightToeBase",
        "LeftHand",
        "RightHand",
        "Head",
    ];
    let idx: Vec<usize> = names.iter().filter_map(|n| skeleton.find(n)).collect();
    println!("frame  {}", names.map(|n| format!("{n:>22}")).join(""));
    for f in (0..motion.len_frames()).step_by(motion.len_frames() / 24) {
        let p = motion.poses()[f].world_positions(skeleton);
        let row: String = idx
            .iter()
            .map(|&i| format!("  ({:6.1},{:5.1},{:6.1})", p[i].x, p[i].y, p[i].z))
            .collect();
        println!("{f:5} {row}");
    }
}

/// The heading (radians about +y) of a root rotation: where its +z points on the ground.
fn heading(q: DQuat) -> f64 {
    let f = q * DVec3::Z;
    f.x.atan2(f.z)
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// An RGB image with a few drawing helpers.
struct Image {
    width: usize,
    height: usize,
    pixels: Vec<[u8; 3]>,
}

impl Image {
    fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![[255; 3]; width * height],
        }
    }

    fn dot(&mut self, x: i64, y: i64, color: [u8; 3], radius: i64) {
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                let (px, py) = (x + dx, y + dy);
                if px >= 0 && py >= 0 && (px as usize) < self.width && (py as usize) < self.height {
                    self.pixels[py as usize * self.width + px as usize] = color;
                }
            }
        }
    }

    fn line(&mut self, a: (f64, f64), b: (f64, f64), color: [u8; 3]) {
        let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) as usize).max(1);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let x = a.0 + t * (b.0 - a.0);
            let y = a.1 + t * (b.1 - a.1);
            self.dot(x.round() as i64, y.round() as i64, color, 1);
        }
    }

    fn save(&self, path: &Path) -> anyhow::Result<()> {
        let mut bytes = format!("P6\n{} {}\n255\n", self.width, self.height).into_bytes();
        for p in &self.pixels {
            bytes.extend_from_slice(p);
        }
        std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
    }
}

const RED: [u8; 3] = [210, 40, 40];
const BLUE: [u8; 3] = [40, 70, 210];
const BLACK: [u8; 3] = [20, 20, 20];
const GREY: [u8; 3] = [170, 170, 170];

/// Bone segments (from, to) in world space, with a colour: left red, right blue, the rest black.
fn bones(motion: &Motion, frame: usize) -> Vec<(DVec3, DVec3, [u8; 3])> {
    let skeleton = motion.skeleton();
    let world = motion.poses()[frame].world_transforms(skeleton);
    let mut out = Vec::new();
    for (i, joint) in skeleton.joints().iter().enumerate() {
        let color = if joint.name.starts_with('L') && joint.name != "LowerBack" {
            RED
        } else if joint.name.starts_with('R') {
            BLUE
        } else {
            BLACK
        };
        if let Some(p) = joint.parent {
            out.push((world[p].1, world[i].1, color));
        }
        if let Some(end) = joint.end_site {
            out.push((world[i].1, world[i].1 + world[i].0 * end, color));
        }
    }
    out
}

/// Eight frames spread over the first four seconds of a block (from 0.5 s in, past the blend),
/// each drawn from the front (top row) and from the performer's right side (bottom row), in the
/// frame of the root's heading and ground position.
fn contact_sheet(motion: &Motion, start: usize, end: usize, path: &Path) -> anyhow::Result<()> {
    const CELL_W: usize = 170;
    const CELL_H: usize = 230;
    const SCALE: f64 = 7.0;
    const CELLS: usize = 8;
    let mut image = Image::new(CELL_W * CELLS, CELL_H * 2);
    let fps = motion.fps();
    let first = start + (0.5 * fps) as usize;
    let span = ((end - first) as f64).min(4.0 * fps);
    for c in 0..CELLS {
        let frame = first + (span * c as f64 / CELLS as f64) as usize;
        let root = motion.poses()[frame].translations[0];
        let turn = DQuat::from_rotation_y(-heading(motion.poses()[frame].rotations[0]));
        for row in 0..2 {
            let (ox, oy) = ((c * CELL_W) as f64, (row * CELL_H) as f64);
            let ground_y = oy + CELL_H as f64 - 20.0;
            let project = |p: DVec3| -> (f64, f64) {
                let local = turn * (p - DVec3::new(root.x, 0.0, root.z));
                // Front view: the performer faces us, so their left (+x) is on our right.
                // Side view: seen from their right, forward (+z) to our right.
                let h = if row == 0 { local.x } else { local.z };
                (
                    ox + CELL_W as f64 / 2.0 + SCALE * h,
                    ground_y - SCALE * local.y,
                )
            };
            image.line((ox, ground_y), (ox + CELL_W as f64 - 1.0, ground_y), GREY);
            image.line((ox, oy), (ox, oy + CELL_H as f64 - 1.0), GREY);
            let mut segments = bones(motion, frame);
            // Draw the far side first in the side view (the left limbs are far from a right-side
            // viewer).
            if row == 1 {
                segments.sort_by_key(|s| if s.2 == RED { 0 } else { 1 });
            }
            for (a, b, color) in segments {
                image.line(project(a), project(b), color);
            }
        }
    }
    image.save(path)
}

/// The root's path seen from above, block by block in alternating colours, ticks every second.
fn path_image(capture: &SynthCapture, path: &Path) -> anyhow::Result<()> {
    let motion = &capture.motion;
    let positions: Vec<DVec3> = motion.poses().iter().map(|p| p.translations[0]).collect();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in &positions {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let size = 600.0;
    let extent = (hi.x - lo.x).max(hi.z - lo.z).max(1.0);
    let scale = (size - 40.0) / extent;
    let mut image = Image::new(size as usize, size as usize);
    let to_px = |p: DVec3| {
        (
            20.0 + (p.x - lo.x) * scale,
            size - 20.0 - (p.z - lo.z) * scale,
        )
    };
    for (k, (start, end, label)) in capture.labels.iter().enumerate() {
        let color = if label == "walk" {
            if k % 2 == 0 { RED } else { BLUE }
        } else {
            BLACK
        };
        for f in *start..(*end).min(positions.len() - 1) {
            image.line(to_px(positions[f]), to_px(positions[f + 1]), color);
        }
    }
    let fps = motion.fps() as usize;
    for p in positions.iter().step_by(fps) {
        let (x, y) = to_px(*p);
        image.dot(x as i64, y as i64, GREY, 2);
    }
    image.save(path)
}
