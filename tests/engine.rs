//! The faithful engine on real captures: the fast engine equals the reference engine to the last
//! bit, the table is invariant to where the performer stands and faces, and the paper's own
//! sanity figures hold (K = n gives R = 1, E' = 0, F = 1/w).

#![allow(clippy::unwrap_used)] // Integration tests: a failed unwrap is a failed test.

mod common;

use std::sync::Arc;

use glam::{DQuat, DVec3};
use repertoire::analysis::distance::DistanceTable;
use repertoire::analysis::features::{FeatureParams, JointCompare, PoseFeatures, counterparts};
use repertoire::analysis::fitness::{Engine, FitnessParams};
use repertoire::analysis::ga::{Ga, GaError, GaParams};
use repertoire::analysis::prepare;
use repertoire::analysis::sweep;
use repertoire::motion::{Motion, Pose, Skeleton, bvh};
use repertoire::run::{Mode, RunSettings};

fn load(rel: &str) -> Motion {
    bvh::load(&common::data(rel)).expect("load").motion
}

/// The faithful mode's settings, on `engine`.
fn faithful(engine: Engine) -> RunSettings {
    RunSettings {
        engine,
        ..RunSettings::for_mode(Mode::Faithful)
    }
}

/// The faithful mode's fitness at `k`.
fn fitness(k: usize) -> FitnessParams {
    FitnessParams {
        k,
        ..faithful(Engine::Fast).fitness_template()
    }
}

fn short_ga(generations: usize) -> GaParams {
    GaParams {
        generations,
        ..GaParams::default()
    }
}

#[test]
fn fast_engine_equals_reference_engine() {
    let motion = load(common::CMU_86_01);
    let mut results = Vec::new();
    for engine in [Engine::Reference, Engine::Fast] {
        let prepared = prepare(&motion, &faithful(engine).analysis_params()).unwrap();
        let mut ga = Ga::new(&prepared.problem, fitness(4), short_ga(60), 11).unwrap();
        ga.run(|_| {});
        let (genome, eval) = ga.best();
        let history: Vec<(u64, u64)> = ga
            .history()
            .iter()
            .map(|h| (h.best_fitness.to_bits(), h.mean_fitness.to_bits()))
            .collect();
        results.push((
            genome.clone(),
            eval.fitness.to_bits(),
            eval.segments.clone(),
            eval.assignment.clone(),
            eval.medoids.clone(),
            history,
        ));
    }
    assert_eq!(results[0], results[1]);
}

#[test]
fn parallel_table_equals_reference_table() {
    let motion = load(common::CMU_13_30);
    let features = PoseFeatures::extract(&motion, 4, &FeatureParams::default()).unwrap();
    let a = DistanceTable::build_reference(&features);
    let b = DistanceTable::build_parallel(&features);
    assert_eq!(a, b);
    assert!(a.d_max() > 0.0);
}

/// The default features, comparing joints by `compare`, with the paper's velocity term on so
/// that every term is exercised.
fn compared_by(compare: JointCompare) -> FeatureParams {
    FeatureParams {
        compare,
        velocity_weight: 0.01,
        ..FeatureParams::default()
    }
}

#[test]
fn single_precision_kernel_matches_the_definition() {
    let motion = load(common::CMU_86_01);
    for compare in [JointCompare::Rotations, JointCompare::Directions] {
        let features = PoseFeatures::extract(&motion, 4, &compared_by(compare)).unwrap();
        let table = DistanceTable::build_parallel(&features);
        let n = features.frames;
        let mut worst = 0f64;
        for a in (0..n).step_by(37) {
            for b in (0..n).step_by(23) {
                let exact = features.distance(a, b);
                let err = (table.get(a, b) - exact).abs() / exact.max(1e-3);
                worst = worst.max(err);
            }
        }
        assert!(worst < 1e-4, "{compare:?}: worst relative error {worst}");
        assert!(table.d_max() > 0.0, "{compare:?}");
    }
}

/// `motion` on a skeleton whose rest pose sets up `joint` differently: its bones (its children's
/// offsets) turned by `turn`, and its rotation and its children's undoing that turn, so that
/// every joint is where it was in every frame. Two skeletons of one rig can differ like this.
fn rest_pose_turned(motion: &Motion, joint: &str, turn: DQuat) -> Motion {
    let skeleton = motion.skeleton();
    let j = skeleton.find(joint).unwrap();
    let children: Vec<usize> = skeleton.children(j).collect();
    let mut joints = skeleton.joints().to_vec();
    for &c in &children {
        joints[c].offset = turn * joints[c].offset;
    }
    let poses = motion
        .poses()
        .iter()
        .map(|p| {
            let mut p = p.clone();
            p.rotations[j] *= turn.conjugate();
            for &c in &children {
                p.translations[c] = turn * p.translations[c];
                p.rotations[c] = turn * p.rotations[c];
            }
            p
        })
        .collect();
    let skeleton = Arc::new(Skeleton::new(joints).unwrap());
    Motion::new(skeleton, motion.frame_time_secs(), poses).unwrap()
}

#[test]
fn bone_directions_ignore_how_a_rest_pose_is_set_up_and_rotations_do_not() {
    let motion = load("cmu_exercise/13_29.bvh");
    let turn = DQuat::from_axis_angle(DVec3::new(0.3, 1.0, -0.5).normalize(), 0.4);
    let turned = rest_pose_turned(&motion, "LeftArm", turn);
    // The same places in every frame.
    for (a, b) in motion.poses().iter().zip(turned.poses()).step_by(50) {
        let (pa, pb) = (
            a.world_positions(motion.skeleton()),
            b.world_positions(turned.skeleton()),
        );
        for (x, y) in pa.iter().zip(&pb) {
            assert!((*x - *y).length() < 1e-9, "{x} vs {y}");
        }
    }
    let gap = |compare: JointCompare| {
        let params = compared_by(compare);
        let a = PoseFeatures::extract(&motion, 8, &params).unwrap();
        let b = PoseFeatures::extract(&turned, 8, &params).unwrap();
        let (ka, kb) = (
            repertoire::analysis::distance::RowKernel::new(&a),
            repertoire::analysis::distance::RowKernel::new(&b),
        );
        let mut row = vec![0f32; a.frames];
        let mut worst = 0f64;
        for f in 0..a.frames {
            ka.fill_row_against(&kb, f, 0, &mut row);
            worst = worst.max(row[f] as f64);
        }
        worst
    };
    let directions = gap(JointCompare::Directions);
    let rotations = gap(JointCompare::Rotations);
    assert!(
        directions < 1e-5,
        "the same poses {directions} apart by bone directions"
    );
    assert!(
        rotations > 0.1,
        "the same poses only {rotations} apart by rotations"
    );
}

/// The same motion, turned about the vertical and moved across the floor.
fn moved(motion: &Motion, yaw: f64, shift: DVec3) -> Motion {
    let turn = DQuat::from_rotation_y(yaw);
    let poses: Vec<Pose> = motion
        .poses()
        .iter()
        .map(|p| {
            let mut p = p.clone();
            p.rotations[0] = turn * p.rotations[0];
            p.translations[0] = turn * p.translations[0] + shift;
            p
        })
        .collect();
    Motion::new(
        Arc::clone(motion.skeleton()),
        motion.frame_time_secs(),
        poses,
    )
    .unwrap()
}

#[test]
fn distance_ignores_position_and_heading_but_not_height() {
    let motion = load(common::CMU_13_30);
    let params = FeatureParams::default();
    let base = DistanceTable::build_parallel(&PoseFeatures::extract(&motion, 8, &params).unwrap());
    let turned = moved(&motion, 2.1, DVec3::new(40.0, 0.0, -25.0));
    let other = DistanceTable::build_parallel(&PoseFeatures::extract(&turned, 8, &params).unwrap());
    let n = base.frames();
    let mut worst = 0f64;
    for a in 0..n {
        for b in 0..n {
            worst = worst.max((base.get(a, b) - other.get(a, b)).abs() / base.d_max());
        }
    }
    assert!(
        worst < 1e-5,
        "heading and position changed the table by {worst} of d_max"
    );

    // Raising the performer by a whole leg length on every other frame must show.
    let leg = PoseFeatures::extract(&motion, 8, &params)
        .unwrap()
        .leg_length;
    let mut poses = motion.poses().to_vec();
    for p in poses.iter_mut().step_by(2) {
        p.translations[0].y += leg;
    }
    let raised = Motion::new(
        Arc::clone(motion.skeleton()),
        motion.frame_time_secs(),
        poses,
    )
    .unwrap();
    let features = PoseFeatures::extract(&raised, 1, &params).unwrap();
    let plain = PoseFeatures::extract(&motion, 1, &params).unwrap();
    let lift = features.distance(0, 1) - plain.distance(0, 1);
    assert!(lift > 0.5, "a leg length of height added only {lift}");
}

#[test]
fn k_equal_to_the_segment_count_gives_r_1_e_0_f_4() {
    let motion = load(common::CMU_13_30);
    let prepared = prepare(&motion, &faithful(Engine::Fast).analysis_params()).unwrap();
    let n = prepared.problem.cuts.max_segments();
    let mut ga = Ga::new(&prepared.problem, fitness(n), short_ga(3), 1).unwrap();
    ga.run(|_| {});
    let (_, best) = ga.best();
    assert_eq!(best.segments.len(), n);
    assert_eq!(best.compression, 1.0);
    assert_eq!(best.reconstruction_error, 0.0);
    assert_eq!(best.fitness, 4.0);
}

#[test]
fn too_many_classes_is_a_clear_error() {
    let motion = load(common::CMU_13_30);
    let prepared = prepare(&motion, &faithful(Engine::Fast).analysis_params()).unwrap();
    let n = prepared.problem.cuts.max_segments();
    let err = sweep::sweep(
        &prepared.problem,
        fitness(1),
        &GaParams::default(),
        &sweep::SweepPlan {
            ks: vec![5, n + 1],
            runs_per_k: 1,
            seed: 1,
            select: sweep::KSelection::Fitness,
            refine_secs: 0.0,
        },
        |_| {},
    )
    .unwrap_err();
    assert!(matches!(err, GaError::TooManyClasses { k, max, .. } if k == n + 1 && max == n));
    assert!(err.to_string().contains(&format!("at most {n}")), "{err}");
}

#[test]
fn same_seed_same_classes_other_seed_other_search() {
    let motion = load(common::CMU_86_01);
    let prepared = prepare(&motion, &faithful(Engine::Fast).analysis_params()).unwrap();
    let run = |seed| {
        let mut ga = Ga::new(&prepared.problem, fitness(6), short_ga(40), seed).unwrap();
        ga.run(|_| {});
        let history: Vec<u64> = ga
            .history()
            .iter()
            .map(|h| h.mean_fitness.to_bits())
            .collect();
        (ga.best().0.clone(), history)
    };
    let a = run(5);
    assert_eq!(a, run(5));
    // Another seed draws another initial population, so the mean fitness history differs.
    assert_ne!(a.1, run(6).1);
}

#[test]
fn elitism_never_loses_the_best() {
    let motion = load(common::CMU_13_30);
    let prepared = prepare(&motion, &faithful(Engine::Fast).analysis_params()).unwrap();
    let mut ga = Ga::new(&prepared.problem, fitness(6), short_ga(80), 3).unwrap();
    ga.run(|_| {});
    let h = ga.history();
    assert!(h.windows(2).all(|w| w[1].best_fitness >= w[0].best_fitness));
    // The mean of a population of equal strings may round one ulp above their value.
    assert!(
        h.iter()
            .all(|r| r.mean_fitness <= r.best_fitness * (1.0 + 1e-12))
    );
    assert!(
        h.last().unwrap().best_fitness > h[0].best_fitness,
        "the search found nothing better"
    );
}

/// The default mode's settings, on `engine`.
fn default_mode(engine: Engine) -> RunSettings {
    RunSettings {
        engine,
        ..RunSettings::default()
    }
}

#[test]
fn default_mode_fast_engine_equals_reference_engine() {
    let motion = load(common::CMU_13_30);
    let fitness = FitnessParams {
        k: 5,
        ..default_mode(Engine::Fast).fitness_template()
    };
    let mut results = Vec::new();
    for engine in [Engine::Reference, Engine::Fast] {
        let prepared = prepare(&motion, &default_mode(engine).analysis_params()).unwrap();
        let mut ga = Ga::new(&prepared.problem, fitness, short_ga(30), 4).unwrap();
        ga.run(|_| {});
        let (genome, eval) = ga.best();
        results.push((
            genome.clone(),
            eval.fitness.to_bits(),
            eval.silhouette.to_bits(),
            eval.assignment.clone(),
            eval.medoids.clone(),
        ));
    }
    assert_eq!(results[0], results[1]);
}

/// The motion mirrored through the x = 0 plane of a CMU skeleton (whose zero pose faces +z with
/// the left side at +x): left and right joints swapped, every local rotation reflected.
fn mirrored_cmu(motion: &Motion) -> Motion {
    let skeleton = motion.skeleton();
    let pairs = counterparts(skeleton);
    let reflect = |q: DQuat| DQuat::from_xyzw(q.x, -q.y, -q.z, q.w);
    let poses = motion
        .poses()
        .iter()
        .map(|p| {
            let mut out = p.clone();
            for (j, &other) in pairs.iter().enumerate() {
                out.rotations[j] = reflect(p.rotations[other]);
            }
            let t = p.translations[0];
            out.translations[0] = DVec3::new(-t.x, t.y, t.z);
            out
        })
        .collect();
    Motion::new(Arc::clone(skeleton), motion.frame_time_secs(), poses).unwrap()
}

/// [`mirrored_cmu`] with the skeleton mirrored too (each joint takes its counterpart's offsets,
/// reflected), so that every joint of every frame is exactly where the reflection puts its
/// counterpart: CMU's offsets are not quite symmetric (its spine leans a little to one side).
fn mirrored_cmu_skeleton_too(motion: &Motion) -> Motion {
    let skeleton = motion.skeleton();
    let pairs = counterparts(skeleton);
    let reflect = |v: DVec3| DVec3::new(-v.x, v.y, v.z);
    let mut joints = skeleton.joints().to_vec();
    for (j, &other) in pairs.iter().enumerate() {
        joints[j].offset = reflect(skeleton.joints()[other].offset);
        joints[j].end_site = skeleton.joints()[other].end_site.map(reflect);
    }
    let rotations = mirrored_cmu(motion);
    let poses = motion
        .poses()
        .iter()
        .zip(rotations.poses())
        .map(|(p, m)| {
            let mut out = m.clone();
            for (j, &other) in pairs.iter().enumerate() {
                out.translations[j] = reflect(p.translations[other]);
            }
            out
        })
        .collect();
    let skeleton = Arc::new(Skeleton::new(joints).unwrap());
    Motion::new(skeleton, motion.frame_time_secs(), poses).unwrap()
}

#[test]
fn mirrored_bone_directions_are_those_of_the_mirrored_motion() {
    let motion = load("cmu_exercise/13_29.bvh");
    let params = compared_by(JointCompare::Directions);
    let features = PoseFeatures::extract(&motion, 4, &params).unwrap();
    assert!(
        features.bone_joints.len() >= 8,
        "{:?}",
        features.bone_joints
    );
    let claimed = features.mirrored(&motion).unwrap();
    let actual = PoseFeatures::extract(&mirrored_cmu_skeleton_too(&motion), 4, &params).unwrap();
    let pairs = [
        (&claimed.bones, &actual.bones, 1e-9),
        (&claimed.bone_velocities, &actual.bone_velocities, 1e-6),
    ];
    for (claimed, actual, tolerance) in pairs {
        assert_eq!(claimed.len(), actual.len());
        for (a, b) in claimed.iter().zip(actual) {
            assert!((*a - *b).length() < tolerance, "{a} vs {b}");
        }
    }
    // Not the plain features: the capture is not its own mirror image.
    let moved = features
        .bones
        .iter()
        .zip(&claimed.bones)
        .map(|(a, b)| (*a - *b).length())
        .fold(0f64, f64::max);
    assert!(moved > 0.5, "mirroring moved no bone by more than {moved}");
}

#[test]
fn mirrored_features_are_the_features_of_the_mirrored_motion() {
    let motion = load("cmu_exercise/13_29.bvh");
    let params = FeatureParams::default();
    let features = PoseFeatures::extract(&motion, 4, &params).unwrap();
    let claimed = features.mirrored(&motion).unwrap();
    let actual = PoseFeatures::extract(&mirrored_cmu(&motion), 4, &params).unwrap();
    let angle = |a: DQuat, b: DQuat| repertoire::motion::rotation::rotation_angle_between(a, b);
    for (a, b) in claimed.rotations.iter().zip(&actual.rotations) {
        assert!(angle(*a, *b) < 1e-9, "{a} vs {b}");
    }
    for (a, b) in claimed
        .angular_velocities
        .iter()
        .zip(&actual.angular_velocities)
    {
        assert!((*a - *b).length() < 1e-6, "{a} vs {b}");
    }
    for (a, b) in claimed.root_velocities.iter().zip(&actual.root_velocities) {
        assert!((*a - *b).length() < 1e-9, "{a} vs {b}");
    }
    // Mirroring twice gives the original back.
    let twice = claimed.mirrored(&motion).unwrap();
    for (a, b) in twice.rotations.iter().zip(&features.rotations) {
        assert!(angle(*a, *b) < 1e-9);
    }
}

#[test]
fn a_left_knee_raise_matches_a_right_one_only_when_mirrored() {
    // 13_29 alternates knee raises between about 22 s and 31 s. A stretch of left raises and the
    // mirror image of a stretch of right raises are far closer than the plain stretches.
    let motion = load("cmu_exercise/13_29.bvh");
    let params = FeatureParams::default();
    let features = PoseFeatures::extract(&motion, 4, &params).unwrap();
    let mirrored = features.mirrored(&motion).unwrap();
    let knee = features
        .joint_names
        .iter()
        .position(|n| n == "LeftUpLeg")
        .unwrap();
    let c = features.weights.len();
    // Frames (at 30 fps) where the left hip flexes most, and where the right one does (the
    // mirrored left hip is the right hip).
    let flex = |f: &PoseFeatures, t: usize| {
        repertoire::motion::rotation::rotation_angle_between(
            f.rotations[t * c + knee],
            DQuat::IDENTITY,
        )
    };
    let span = 22 * 30..31 * 30;
    let left = span
        .clone()
        .max_by(|&a, &b| flex(&features, a).total_cmp(&flex(&features, b)))
        .unwrap();
    let right = span
        .max_by(|&a, &b| flex(&mirrored, a).total_cmp(&flex(&mirrored, b)))
        .unwrap();
    let plain = features.distance(left, right);
    let kernel_a = repertoire::analysis::distance::RowKernel::new(&features);
    let kernel_m = repertoire::analysis::distance::RowKernel::new(&mirrored);
    let mut row = vec![0f32; features.frames];
    kernel_a.fill_row_against(&kernel_m, left, 0, &mut row);
    let mirror = row[right] as f64;
    assert!(mirror < 0.5 * plain, "mirrored {mirror} vs plain {plain}");
}
