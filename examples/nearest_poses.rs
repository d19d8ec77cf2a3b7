//! How far one labelled movement is from every other, pose by pose, and which joints make the
//! distance: for each frame of the target movement, the nearest pose among the frames of each
//! other (capture, label), averaged over the target's frames, with the share of each term of the
//! pose distance. It is how `docs/quality.md` ("Several performers") looked at why one
//! performer's squat lands apart from another's.
//!
//! ```sh
//! cargo run --release --example nearest_poses -- rotations|directions CAPTURE:LABEL \
//!     A.bvh A.labels.csv [B.bvh B.labels.csv ...]
//! ```
//!
//! CAPTURE is a BVH file's stem (`14_14:Squat`). Poses are single frames at about 30 fps; the
//! default pose context and mirroring are left out, so the figures are of the pose distance alone.

use std::path::Path;

use anyhow::{Context, bail};
use repertoire::analysis::features::{FeatureParams, JointCompare, PoseFeatures};
use repertoire::eval::labels::Labels;
use repertoire::motion::bvh;
use repertoire::motion::rotation::rotation_angle_between;

/// One labelled stretch's analysis frames.
struct Group {
    capture: usize,
    name: String,
    frames: Vec<usize>,
}

/// Every term of `d(x, y)` between frame `x` of `a` and frame `y` of `b`, in the order of
/// [`term_names`] (the velocity term, 0 in the default mode, is left out).
fn terms(a: &PoseFeatures, x: usize, b: &PoseFeatures, y: usize) -> Vec<f64> {
    let c = a.weights.len();
    let mut out: Vec<f64> = (0..c)
        .map(|k| {
            let t = rotation_angle_between(a.rotations[x * c + k], b.rotations[y * c + k]);
            a.weights[k] * t * t
        })
        .collect();
    let d = a.bone_weights.len();
    out.extend(
        (0..d).map(|k| {
            a.bone_weights[k] * (a.bones[x * d + k] - b.bones[y * d + k]).length_squared()
        }),
    );
    let dh = a.heights[x] - b.heights[y];
    out.push(a.height_weight * dh * dh);
    out
}

fn term_names(f: &PoseFeatures, motion: &repertoire::motion::Motion) -> Vec<String> {
    let joints = motion.skeleton().joints();
    f.joint_names
        .iter()
        .cloned()
        .chain(f.bone_joints.iter().map(|&j| joints[j].name.clone()))
        .chain(["height".to_string()])
        .collect()
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 || !args.len().is_multiple_of(2) {
        bail!("usage: nearest_poses rotations|directions CAPTURE:LABEL A.bvh A.labels.csv ...");
    }
    let compare = match args[0].as_str() {
        "rotations" => JointCompare::Rotations,
        "directions" => JointCompare::Directions,
        other => bail!("{other}: not rotations or directions"),
    };
    let params = FeatureParams {
        compare,
        ..FeatureParams::default()
    };
    let target = &args[1];
    let (mut features, mut groups, mut stems, mut names) = (vec![], vec![], vec![], vec![]);
    for pair in args[2..].chunks(2) {
        let motion = bvh::load(Path::new(&pair[0]))?.motion;
        let labels = Labels::load(&pair[1])?;
        let stride = ((1.0 / motion.frame_time_secs() / 30.0).round() as usize).max(1);
        let f = PoseFeatures::extract(&motion, stride, &params)?;
        let stem = Path::new(&pair[0])
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        for span in labels.spans.iter().filter(|s| !s.is_window()) {
            groups.push(Group {
                capture: features.len(),
                name: format!("{stem}:{}", span.label),
                frames: (span.start_frame.div_ceil(stride)..span.end_frame.div_ceil(stride))
                    .filter(|&t| t < f.frames)
                    .collect(),
            });
        }
        names = term_names(&f, &motion);
        stems.push(stem);
        features.push(f);
    }
    let mine = groups
        .iter()
        .find(|g| &g.name == target)
        .with_context(|| format!("no labelled movement {target} among {}", stems.join(", ")))?;
    println!("{target}: mean over its frames of the distance to the nearest pose of each movement");
    println!("| movement | distance | {} |", names.join(" | "));
    println!("|---|---|{}", "---|".repeat(names.len()));
    for g in &groups {
        let (a, b) = (&features[mine.capture], &features[g.capture]);
        let mut sum = vec![0.0; names.len()];
        for &x in &mine.frames {
            let nearest = g
                .frames
                .iter()
                .map(|&y| terms(a, x, b, y))
                .min_by(|p, q| p.iter().sum::<f64>().total_cmp(&q.iter().sum::<f64>()))
                .unwrap_or_default();
            for (s, t) in sum.iter_mut().zip(nearest) {
                *s += t;
            }
        }
        let n = mine.frames.len().max(1) as f64;
        let total: f64 = sum.iter().sum::<f64>() / n;
        let parts: Vec<String> = sum.iter().map(|s| format!("{:.2}", s / n)).collect();
        println!("| {} | {total:.2} | {} |", g.name, parts.join(" | "));
    }
    Ok(())
}
