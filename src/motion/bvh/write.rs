//! The BVH exporter: our own, because `bvh_anim`'s writes two decimals and wrong frame times.

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use super::{BvhError, MAX_FRAME_TIME_SECS, MIN_FRAME_TIME_SECS, bvh_tokens, file_label};
use crate::motion::rotation;
use crate::motion::{ChannelKind, Joint, Motion, Pose};

/// An `InvalidInput` error for a motion the writer cannot express.
fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// Writes `motion` as BVH: the hierarchy (same joint names, offsets, channel order and End Sites)
/// and the MOTION block with the exact frame time and six-decimal channel values (rotations as
/// Euler angles in degrees, in each joint's own channel order).
///
/// Joints are written in depth-first order of the parent links, which is the motion's own order
/// whenever it came from [`parse`](super::parse). Fails with [`io::ErrorKind::InvalidInput`] when a joint's name
/// is not one BVH word or its rotation channels are not none or three different axes.
pub fn write(motion: &Motion, out: &mut impl Write) -> io::Result<()> {
    let joints = motion.skeleton().joints();
    let (children, depth) = tree(joints)?;
    let ft = motion.frame_time_secs();
    if !(MIN_FRAME_TIME_SECS..=MAX_FRAME_TIME_SECS).contains(&ft) {
        return Err(invalid(format!(
            "the frame time {ft} s is outside {MIN_FRAME_TIME_SECS}..={MAX_FRAME_TIME_SECS} s, \
             which the reader accepts"
        )));
    }
    let (mut text, order) = hierarchy_text(joints, &children, &depth)?;
    // Rust's `Display` for f64 is the shortest form that parses back to the same number.
    let _ = write!(
        text,
        "MOTION\nFrames: {}\nFrame Time: {}\n",
        motion.len_frames(),
        motion.frame_time_secs()
    );
    out.write_all(text.as_bytes())?;

    for pose in motion.poses() {
        text.clear();
        push_row(&mut text, joints, &order, pose)?;
        text.push('\n');
        out.write_all(text.as_bytes())?;
    }
    out.flush()
}

/// The children and the depth of each joint, after checking that every joint can be written: a
/// name of one BVH word, and rotation channels of none or three different axes.
fn tree(joints: &[Joint]) -> io::Result<(Vec<Vec<usize>>, Vec<usize>)> {
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); joints.len()];
    let mut depth = vec![0usize; joints.len()];
    for (i, joint) in joints.iter().enumerate() {
        if let Some(p) = joint.parent {
            children[p].push(i);
            depth[i] = depth[p] + 1;
        }
        if bvh_tokens(&joint.name).next().is_none()
            || joint.name.chars().any(char::is_whitespace)
            || joint.name.chars().any(crate::files::is_unprintable)
        {
            return Err(invalid(format!(
                "joint {i}: the name `{}` is not a single printable BVH word",
                crate::files::printable(&joint.name)
            )));
        }
        let axes = joint.rotation_axes();
        if !(axes.is_empty()
            || axes.len() == 3 && rotation::is_tait_bryan([axes[0], axes[1], axes[2]]))
        {
            return Err(invalid(format!(
                "joint {} has rotation channels {axes:?}; only none or three different axes can \
                 be written",
                joint.name
            )));
        }
    }
    Ok((children, depth))
}

/// Appends `d` tabs.
fn indent(text: &mut String, d: usize) {
    text.extend(std::iter::repeat_n('\t', d));
}

/// The `HIERARCHY` section, and the joints in the order it lists them (depth first from the root).
fn hierarchy_text(
    joints: &[Joint],
    children: &[Vec<usize>],
    depth: &[usize],
) -> io::Result<(String, Vec<usize>)> {
    enum Step {
        Open(usize),
        Close(usize),
    }
    let mut order = Vec::with_capacity(joints.len());
    let mut text = String::from("HIERARCHY\n");
    let mut stack = vec![Step::Open(0)];
    while let Some(step) = stack.pop() {
        match step {
            Step::Open(i) => {
                order.push(i);
                push_joint_head(&mut text, &joints[i], depth[i])?;
                stack.push(Step::Close(i));
                stack.extend(children[i].iter().rev().map(|&c| Step::Open(c)));
            }
            Step::Close(i) => {
                let d = depth[i];
                if let Some(e) = joints[i].end_site {
                    indent(&mut text, d + 1);
                    text.push_str("End Site\n");
                    indent(&mut text, d + 1);
                    text.push_str("{\n");
                    indent(&mut text, d + 2);
                    push_offset(&mut text, e, &joints[i].name)?;
                    indent(&mut text, d + 1);
                    text.push_str("}\n");
                }
                indent(&mut text, d);
                text.push_str("}\n");
            }
        }
    }
    Ok((text, order))
}

/// Appends `OFFSET x y z` and a newline, refusing a value the reader would refuse.
fn push_offset(text: &mut String, o: glam::DVec3, joint: &str) -> io::Result<()> {
    text.push_str("OFFSET");
    for v in o.to_array() {
        text.push(' ');
        push_value(text, v).map_err(|()| {
            invalid(format!(
                "an OFFSET of {} is {v}, which is outside the f32 range a BVH reader holds",
                crate::files::printable(joint)
            ))
        })?;
    }
    text.push('\n');
    Ok(())
}

/// The largest magnitude written: the reader's bound, [`MAX_VALUE`](super::MAX_VALUE), which an
/// `f32` holds exactly, so it reads back as itself.
const LARGEST: f64 = super::MAX_VALUE;

/// Appends `v` with six decimals (`-0.000000` as `0.000000`), or fails when the reader would
/// refuse it: not finite, or beyond its bound (which also keeps it under its 64 characters).
fn push_value(text: &mut String, v: f64) -> Result<(), ()> {
    if !(v.is_finite() && v.abs() <= LARGEST) {
        return Err(());
    }
    let start = text.len();
    let _ = write!(text, "{v:.6}");
    // A tiny negative value would print as `-0.000000`; write it as plain zero.
    if &text[start..] == "-0.000000" {
        text.replace_range(start..start + 1, "");
    }
    Ok(())
}

/// Appends the opening of `joint`'s block at depth `d`: its keyword and name, `{`, `OFFSET` and
/// `CHANNELS`.
fn push_joint_head(text: &mut String, joint: &Joint, d: usize) -> io::Result<()> {
    indent(text, d);
    let keyword = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    let _ = writeln!(text, "{keyword} {}", joint.name);
    indent(text, d);
    text.push_str("{\n");
    indent(text, d + 1);
    push_offset(text, joint.offset, &joint.name)?;
    if !joint.channels.is_empty() {
        indent(text, d + 1);
        let _ = write!(text, "CHANNELS {}", joint.channels.len());
        for c in &joint.channels {
            let _ = write!(text, " {}", c.bvh_name());
        }
        text.push('\n');
    }
    Ok(())
}

/// Appends the channel values of `pose`, joints in `order`, separated by single spaces.
fn push_row(text: &mut String, joints: &[Joint], order: &[usize], pose: &Pose) -> io::Result<()> {
    let mut first = true;
    for &i in order {
        let joint = &joints[i];
        let axes = joint.rotation_axes();
        let euler_deg = if axes.len() == 3 {
            rotation::euler_from_quat([axes[0], axes[1], axes[2]], pose.rotations[i])
                .map(f64::to_degrees)
        } else {
            [0.0; 3]
        };
        let mut next_rotation = 0;
        for c in &joint.channels {
            let v = match c.kind {
                ChannelKind::Position => pose.translations[i][c.axis.index()],
                ChannelKind::Rotation => {
                    let v = euler_deg[next_rotation];
                    next_rotation += 1;
                    v
                }
            };
            if !first {
                text.push(' ');
            }
            first = false;
            push_value(text, v).map_err(|()| {
                invalid(format!(
                    "a channel value of {} is {v}, which is outside the f32 range a BVH reader \
                     holds",
                    crate::files::printable(&joint.name)
                ))
            })?;
        }
    }
    Ok(())
}

/// Saves `motion` to `path` atomically through [`crate::files::write_atomic`]: the whole file is
/// made in memory first, so a motion the writer cannot express never touches the disk, and a
/// failed write never leaves a half-written file nor clobbers an existing one.
pub fn save(motion: &Motion, path: &Path) -> Result<(), BvhError> {
    let io_err = |cause| BvhError::Io {
        file: file_label(path),
        cause,
    };
    let mut bytes = Vec::new();
    write(motion, &mut bytes).map_err(io_err)?;
    crate::files::write_atomic(path, &bytes).map_err(io_err)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::super::fixtures::{SMALL, close, deg, ok, with_line};
    use super::super::parse;
    use super::*;
    use crate::motion::Skeleton;
    use crate::motion::rotation::TAIT_BRYAN_ORDERS;

    #[test]
    fn every_rotation_order_composes_in_listed_order_and_round_trips() {
        for order in TAIT_BRYAN_ORDERS {
            let names: Vec<String> = order
                .iter()
                .map(|a| format!("{}rotation", a.letter()))
                .collect();
            let text = with_line(9, &format!("\t\tCHANNELS 3 {}", names.join(" ")));
            let m = ok(&text).motion;
            let q = m.poses()[0].rotations[1];
            assert!(close(q, deg(&order, &[40.0, 50.0, 60.0])), "{order:?}");
            let mut out = Vec::new();
            write(&m, &mut out).unwrap();
            let again = parse(&out, "again.bvh").unwrap().motion;
            assert_eq!(again.skeleton().joints()[1].rotation_axes(), order);
            for (a, b) in m.poses().iter().zip(again.poses()) {
                for j in 0..2 {
                    assert!(
                        rotation::rotation_angle_between(a.rotations[j], b.rotations[j]) < 1e-7
                    );
                    assert!((a.translations[j] - b.translations[j]).length() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn writing_keeps_the_file_form() {
        let m = ok(SMALL).motion;
        let mut out = Vec::new();
        write(&m, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("Frame Time: 0.0333333\n"), "{text}");
        assert!(text.contains("Frames: 2\n"));
        assert!(text.contains("\tJOINT Chest\n"));
        assert!(text.contains("\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"));
        assert!(text.contains("\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0.000000 5.000000 0.000000\n"));
        assert!(
            text.ends_with(
                "1.000000 2.000000 3.000000 10.000000 20.000000 30.000000 40.000000 50.000000 60.000000\n\
                 4.000000 5.000000 6.000000 0.000000 0.000000 0.000000 0.000000 0.000000 90.000000\n"
            ),
            "{text}"
        );
        // A frame time of a second or more is written as it is (bvh_anim gets these wrong).
        let slow = Motion::new(m.skeleton().clone(), 1.5, m.poses().to_vec()).unwrap();
        let mut out = Vec::new();
        write(&slow, &mut out).unwrap();
        assert_eq!(
            parse(&out, "slow.bvh").unwrap().motion.frame_time_secs(),
            1.5
        );
    }

    #[test]
    fn writing_rejects_channel_sets_it_cannot_express() {
        let m = ok(SMALL).motion;
        let mut joints = m.skeleton().joints().to_vec();
        joints[1].channels.truncate(2);
        let skeleton = Arc::new(Skeleton::new(joints).unwrap());
        let bad = Motion::new(skeleton, 0.1, m.poses().to_vec()).unwrap();
        let e = write(&bad, &mut Vec::new()).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
    }

    #[test]
    fn what_the_writer_writes_the_reader_reads_back_at_the_bounds() {
        let m = ok(SMALL).motion;
        let below = MIN_FRAME_TIME_SECS * (1.0 - f64::EPSILON);
        let above = MAX_FRAME_TIME_SECS * (1.0 + f64::EPSILON);
        for ft in [
            MIN_FRAME_TIME_SECS,
            MIN_FRAME_TIME_SECS * (1.0 + 3.0 * f64::EPSILON),
            1.0 / 7.0,
            MAX_FRAME_TIME_SECS * (1.0 - f64::EPSILON),
            MAX_FRAME_TIME_SECS,
        ] {
            let at = Motion::new(m.skeleton().clone(), ft, m.poses().to_vec()).unwrap();
            let mut out = Vec::new();
            write(&at, &mut out).unwrap();
            let back = parse(&out, "b.bvh").unwrap().motion;
            assert_eq!(back.frame_time_secs(), ft);
        }
        for ft in [below, above, 1e-62, 1e9] {
            let at = Motion::new(m.skeleton().clone(), ft, m.poses().to_vec()).unwrap();
            let e = write(&at, &mut Vec::new()).unwrap_err();
            assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{ft}");
            // And the reader refuses the same times written out by hand.
            assert!(parse(with_line(18, &format!("Frame Time: {ft}")).as_bytes(), "t").is_err());
        }
        // The largest values the reader holds (its bound) are written and read back;
        // one beyond is refused by the writer, not written unreadable.
        let big = LARGEST;
        let mut joints = m.skeleton().joints().to_vec();
        joints[1].offset = glam::DVec3::new(big, -big, f64::from(f32::MIN_POSITIVE));
        let mut poses = m.poses().to_vec();
        poses[0].translations[0].x = -big;
        let skeleton = Arc::new(Skeleton::new(joints.clone()).unwrap());
        let at = Motion::new(skeleton, 0.1, poses.clone()).unwrap();
        let mut out = Vec::new();
        write(&at, &mut out).unwrap();
        let back = parse(&out, "b.bvh").unwrap().motion;
        assert_eq!(back.skeleton().joints()[1].offset.x, big);
        assert_eq!(back.poses()[0].translations[0].x, -big);
        poses[0].translations[0].x = 2.0 * big;
        let skeleton = Arc::new(Skeleton::new(joints).unwrap());
        let at = Motion::new(skeleton, 0.1, poses).unwrap();
        let e = write(&at, &mut Vec::new()).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
    }
}
