//! Pose to geometry, on the CPU: bones as capsules, capsules as triangle meshes, pose strips laid
//! out as in the paper's Figures 1 and 2 (a handful of a segment's poses left to right in time,
//! earlier ones faded), a ground grid, and the cameras that frame them. The GPU only receives
//! the vertices made here, so everything about where a figure lands is testable without one.
//!
//! World units are the capture's own (BVH files use centimetres, inches or metres); the world up
//! axis is +y, as in BVH.

use bytemuck::{Pod, Zeroable};
use glam::camera::rh::proj::directx as webgpu;
use glam::camera::rh::view;
use glam::{DQuat, DVec3, Mat4, Vec3, Vec4};

use crate::motion::rotation::split_heading;
use crate::motion::{Motion, Pose, Skeleton};

/// A mesh vertex as the toon shader reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// World position.
    pub position: [f32; 3],
    /// Unit outward normal.
    pub normal: [f32; 3],
    /// Linear RGBA colour.
    pub color: [f32; 4],
}

/// A line vertex (the ground grid).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    /// World position.
    pub position: [f32; 3],
    /// Linear RGBA colour.
    pub color: [f32; 4],
}

/// A bone drawn as a capsule: the points within `radius` of the segment `a`-`b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// One end (the parent joint).
    pub a: Vec3,
    /// The other end (the child joint or end site).
    pub b: Vec3,
    /// Radius in world units.
    pub radius: f32,
    /// Linear RGBA colour.
    pub color: [f32; 4],
}

/// What one draw renders: triangles for the toon and outline passes, lines for the grid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Scene {
    /// Triangle vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle list indices into `vertices`.
    pub indices: Vec<u32>,
    /// Line list vertices, in pairs.
    pub lines: Vec<LineVertex>,
}

/// Facets around a capsule and rings per hemisphere: enough to read as round at strip sizes.
pub const CAPSULE_SEGMENTS: u32 = 12;
/// See [`CAPSULE_SEGMENTS`].
pub const CAPSULE_RINGS: u32 = 4;

impl Scene {
    /// Adds a capsule as a closed mesh with outward normals and counter-clockwise front faces.
    pub fn add_capsule(&mut self, c: &Capsule) {
        let axis = c.b - c.a;
        let w = if axis.length() > 1e-6 {
            axis.normalize()
        } else {
            Vec3::Y
        };
        let u = w.any_orthonormal_vector();
        let v = w.cross(u);
        let base = self.vertices.len() as u32;
        let (segments, rings) = (CAPSULE_SEGMENTS, CAPSULE_RINGS);
        let rows = 2 * rings + 2;
        for r in 0..rows {
            // Rows 0..=rings: the hemisphere at `a`, pole to equator; then the one at `b`.
            let (centre, phi) = if r <= rings {
                (
                    c.a,
                    -std::f32::consts::FRAC_PI_2
                        + r as f32 * std::f32::consts::FRAC_PI_2 / rings as f32,
                )
            } else {
                (
                    c.b,
                    (r - rings - 1) as f32 * std::f32::consts::FRAC_PI_2 / rings as f32,
                )
            };
            for s in 0..=segments {
                let theta = s as f32 * std::f32::consts::TAU / segments as f32;
                let n = phi.cos() * (theta.cos() * u + theta.sin() * v) + phi.sin() * w;
                self.vertices.push(Vertex {
                    position: (centre + c.radius * n).to_array(),
                    normal: n.to_array(),
                    color: c.color,
                });
            }
        }
        let stride = segments + 1;
        for r in 0..rows - 1 {
            for s in 0..segments {
                let p = base + r * stride + s;
                let q = p + stride;
                self.indices
                    .extend_from_slice(&[p, p + 1, q, p + 1, q + 1, q]);
            }
        }
    }

    /// Adds a square grid on the plane `y = height`, centred on `centre`, `cells` cells of `step`
    /// across, with a darker line through the centre.
    pub fn add_grid(&mut self, centre: Vec3, height: f32, step: f32, cells: u32, color: [f32; 4]) {
        let half = cells as f32 * step / 2.0;
        let strong = [color[0] * 0.6, color[1] * 0.6, color[2] * 0.6, color[3]];
        for i in 0..=cells {
            let t = -half + i as f32 * step;
            let c = if i == cells / 2 { strong } else { color };
            for (a, b) in [
                (Vec3::new(t, 0.0, -half), Vec3::new(t, 0.0, half)),
                (Vec3::new(-half, 0.0, t), Vec3::new(half, 0.0, t)),
            ] {
                for p in [a, b] {
                    let p = Vec3::new(centre.x + p.x, height, centre.z + p.z);
                    self.lines.push(LineVertex {
                        position: p.to_array(),
                        color: c,
                    });
                }
            }
        }
    }

    /// The smallest box holding every triangle vertex, `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.vertices.iter().map(|v| Vec3::from_array(v.position));
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }
}

/// The bones of a pose in world space: parent joint to child joint, and joint to end site.
/// Bones shorter than a millionth of the figure (coincident joints) are left out.
pub fn pose_bones(skeleton: &Skeleton, pose: &Pose) -> Vec<(DVec3, DVec3)> {
    let world = pose.world_transforms(skeleton);
    let mut bones = Vec::with_capacity(skeleton.len() * 2);
    for (i, joint) in skeleton.joints().iter().enumerate() {
        let (rotation, position) = world[i];
        if let Some(p) = joint.parent {
            bones.push((world[p].1, position));
        }
        if let Some(end) = joint.end_site {
            bones.push((position, position + rotation * end));
        }
    }
    let size = figure_height(skeleton, pose).max(1e-9);
    bones.retain(|(a, b)| a.distance(*b) > 1e-6 * size);
    bones
}

/// The height of a pose's bounding box of joints, in world units: the figure's size, which sets
/// capsule radii and spacing so any capture's units draw alike.
pub fn figure_height(skeleton: &Skeleton, pose: &Pose) -> f64 {
    let positions = pose.world_positions(skeleton);
    let (lo, hi) = positions
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    if hi > lo { hi - lo } else { 0.0 }
}

/// The capsule radius for a figure of a given height.
pub fn bone_radius(height: f64) -> f32 {
    (0.028 * height) as f32
}

/// Adds one pose's capsules, transformed by `world_from_pose` (a rigid motion), in `color`.
pub fn add_pose(
    scene: &mut Scene,
    skeleton: &Skeleton,
    pose: &Pose,
    world_from_pose: (DQuat, DVec3),
    radius: f32,
    color: [f32; 4],
) {
    let (r, t) = world_from_pose;
    for (a, b) in pose_bones(skeleton, pose) {
        scene.add_capsule(&Capsule {
            a: (r * a + t).as_vec3(),
            b: (r * b + t).as_vec3(),
            radius,
            color,
        });
    }
}

/// The frames a strip shows for the frames `start..end`: `count` of them, evenly spaced, first
/// and last included.
pub fn strip_frames(start: usize, end: usize, count: usize) -> Vec<usize> {
    if end <= start || count == 0 {
        return Vec::new();
    }
    let last = end - 1;
    if count == 1 || last == start {
        return vec![start];
    }
    let n = count.min(end - start);
    (0..n)
        .map(|i| start + (i * (last - start) + (n - 1) / 2) / (n - 1))
        .collect()
}

/// How a pose strip looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StripStyle {
    /// Poses shown. Default 5.
    pub poses: usize,
    /// Horizontal step between poses, in figure heights. Default 0.42.
    pub spacing: f64,
    /// How much of the class colour the first pose keeps (the last keeps all of it), so earlier
    /// poses read as faded. Default 0.3.
    pub first_strength: f32,
    /// The colour poses fade towards (the background). Linear RGBA.
    pub fade_to: [f32; 4],
}

impl Default for StripStyle {
    fn default() -> Self {
        Self {
            poses: 5,
            spacing: 0.42,
            first_strength: 0.3,
            fade_to: [0.93, 0.93, 0.93, 1.0],
        }
    }
}

/// Mixes `color` toward `to`, keeping `strength` of it.
pub fn fade(color: [f32; 4], to: [f32; 4], strength: f32) -> [f32; 4] {
    let s = strength.clamp(0.0, 1.0);
    [
        to[0] + (color[0] - to[0]) * s,
        to[1] + (color[1] - to[1]) * s,
        to[2] + (color[2] - to[2]) * s,
        1.0,
    ]
}

/// The pose strip of frames `start..end` of a motion: each shown pose moved so its root stands at
/// the origin's x, z, turned so the first pose's heading is the rest heading, then stepped along
/// +x in time order and slightly towards the camera (+z) so later poses lie over earlier ones.
pub fn strip_scene(
    motion: &Motion,
    start: usize,
    end: usize,
    color: [f32; 4],
    style: &StripStyle,
) -> Scene {
    let mut scene = Scene::default();
    let frames = strip_frames(start, end.min(motion.len_frames()), style.poses);
    let Some(&first) = frames.first() else {
        return scene;
    };
    let skeleton = motion.skeleton();
    let poses = motion.poses();
    let height = figure_height(skeleton, &poses[first]).max(1e-6);
    let radius = bone_radius(height);
    let (heading, _) = split_heading(poses[first].rotations[0]);
    let unturn = heading.conjugate();
    let n = frames.len();
    for (i, &f) in frames.iter().enumerate() {
        let root = poses[f].translations[0];
        let to_origin = DVec3::new(-root.x, 0.0, -root.z);
        let step = DVec3::new(
            i as f64 * style.spacing * height,
            0.0,
            i as f64 * 0.02 * height,
        );
        // world = unturn * (p + to_origin) + step
        let t = unturn * to_origin + step;
        let strength = if n == 1 {
            1.0
        } else {
            style.first_strength + (1.0 - style.first_strength) * i as f32 / (n - 1) as f32
        };
        let c = fade(color, style.fade_to, strength);
        add_pose(&mut scene, skeleton, &poses[f], (unturn, t), radius, c);
    }
    scene
}

/// A camera: `clip_from_world` as wgpu expects (depth 0 to 1) and where it sits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// World to clip space.
    pub clip_from_world: Mat4,
    /// The eye position, for lighting.
    pub eye: Vec3,
}

impl Camera {
    /// Projects a world point to pixel coordinates (x right, y down) of a `width` by `height`
    /// image, with its depth; `None` behind the camera.
    pub fn to_pixels(&self, p: Vec3, width: u32, height: u32) -> Option<(f32, f32, f32)> {
        let c = self.clip_from_world * Vec4::new(p.x, p.y, p.z, 1.0);
        if c.w <= 0.0 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        Some((
            (ndc.x + 1.0) * 0.5 * width as f32,
            (1.0 - ndc.y) * 0.5 * height as f32,
            ndc.z,
        ))
    }
}

/// The direction strips are seen from: in front (+z), a little to the right and above.
pub fn strip_view_direction() -> Vec3 {
    Vec3::new(0.35, 0.3, 1.0).normalize()
}

/// An orthographic camera looking along `-from` that fits `bounds` into a `width` by `height`
/// image with `margin` (a fraction of the image) on every side, keeping the aspect ratio.
pub fn fit_orthographic(
    bounds: (Vec3, Vec3),
    from: Vec3,
    width: u32,
    height: u32,
    margin: f32,
) -> Camera {
    let (lo, hi) = bounds;
    let centre = (lo + hi) * 0.5;
    let radius = (hi - lo).length().max(1e-6) * 0.5;
    let eye = centre + from.normalize() * radius * 3.0;
    let view = view::look_at_mat4(eye, centre, Vec3::Y);
    // The box's corners in view space give the extent to fit.
    let mut vlo = Vec3::splat(f32::INFINITY);
    let mut vhi = Vec3::splat(f32::NEG_INFINITY);
    for i in 0..8 {
        let corner = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let v = view.transform_point3(corner);
        vlo = vlo.min(v);
        vhi = vhi.max(v);
    }
    let aspect = width.max(1) as f32 / height.max(1) as f32;
    let scale = 1.0 / (1.0 - 2.0 * margin.clamp(0.0, 0.45));
    let mut half_w = (vhi.x - vlo.x) * 0.5 * scale;
    let mut half_h = (vhi.y - vlo.y) * 0.5 * scale;
    if half_w / half_h.max(1e-9) > aspect {
        half_h = half_w / aspect;
    } else {
        half_w = half_h * aspect;
    }
    let (cx, cy) = ((vlo.x + vhi.x) * 0.5, (vlo.y + vhi.y) * 0.5);
    let near = (-vhi.z - radius).max(1e-4);
    let far = -vlo.z + radius;
    let projection = webgpu::orthographic(
        cx - half_w,
        cx + half_w,
        cy - half_h,
        cy + half_h,
        near,
        far,
    );
    Camera {
        clip_from_world: projection * view,
        eye,
    }
}

/// An orbit camera: looks at `target` from `distance` away, `yaw` radians about +y from +z and
/// `pitch` radians above the horizon, with a vertical field of view of 40 degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// The point looked at.
    pub target: Vec3,
    /// Radians about +y, 0 looking from +z.
    pub yaw: f32,
    /// Radians above the horizon, kept within (-1.5, 1.5).
    pub pitch: f32,
    /// Distance from the target, in world units.
    pub distance: f32,
}

impl Orbit {
    /// The camera for a `width` by `height` image.
    pub fn camera(&self, width: u32, height: u32) -> Camera {
        let pitch = self.pitch.clamp(-1.5, 1.5);
        let dir = Vec3::new(
            pitch.cos() * self.yaw.sin(),
            pitch.sin(),
            pitch.cos() * self.yaw.cos(),
        );
        let eye = self.target + dir * self.distance.max(1e-4);
        let view = view::look_at_mat4(eye, self.target, Vec3::Y);
        let aspect = width.max(1) as f32 / height.max(1) as f32;
        let projection = webgpu::perspective(
            40f32.to_radians(),
            aspect,
            self.distance * 0.01,
            self.distance * 100.0,
        );
        Camera {
            clip_from_world: projection * view,
            eye,
        }
    }
}

/// The lowest point any joint reaches over a motion's frames (every `step`-th): the floor.
pub fn floor_height(motion: &Motion, step: usize) -> f64 {
    let skeleton = motion.skeleton();
    motion
        .poses()
        .iter()
        .step_by(step.max(1))
        .flat_map(|p| p.world_positions(skeleton))
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min)
}

/// Converts an sRGB colour (0-255) to linear RGBA for the shaders.
pub fn srgb(r: u8, g: u8, b: u8) -> [f32; 4] {
    let lin = |c: u8| {
        let c = c as f32 / 255.0;
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    [lin(r), lin(g), lin(b), 1.0]
}

/// The colour of class `i`, sRGB: a qualitative palette (Tableau 20 order, strongest first) that
/// keeps neighbouring ids apart.
pub fn class_color_srgb(i: usize) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 20] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
        [174, 199, 232],
        [255, 187, 120],
        [152, 223, 138],
        [255, 152, 150],
        [197, 176, 213],
        [196, 156, 148],
        [247, 182, 210],
        [199, 199, 199],
        [219, 219, 141],
        [158, 218, 229],
    ];
    PALETTE[i % PALETTE.len()]
}

/// [`class_color_srgb`] as linear RGBA.
pub fn class_color(i: usize) -> [f32; 4] {
    let [r, g, b] = class_color_srgb(i);
    srgb(r, g, b)
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use crate::motion::{Joint, Motion};

    fn joint(name: &str, parent: Option<usize>, offset: DVec3, end: Option<DVec3>) -> Joint {
        Joint {
            name: name.into(),
            parent,
            offset,
            channels: Vec::new(),
            end_site: end,
        }
    }

    /// A root at the origin, a 10-unit bone up and an end site 5 further.
    fn stick() -> Arc<Skeleton> {
        Arc::new(
            Skeleton::new(vec![
                joint("Hips", None, DVec3::ZERO, None),
                joint(
                    "Chest",
                    Some(0),
                    DVec3::new(0.0, 10.0, 0.0),
                    Some(DVec3::new(0.0, 5.0, 0.0)),
                ),
            ])
            .unwrap(),
        )
    }

    #[test]
    fn bones_follow_the_hierarchy_and_end_sites() {
        let s = stick();
        let pose = s.rest_pose();
        let bones = pose_bones(&s, &pose);
        assert_eq!(bones.len(), 2);
        assert_eq!(bones[0], (DVec3::ZERO, DVec3::new(0.0, 10.0, 0.0)));
        assert_eq!(
            bones[1],
            (DVec3::new(0.0, 10.0, 0.0), DVec3::new(0.0, 15.0, 0.0))
        );
        assert_eq!(figure_height(&s, &pose), 10.0);
    }

    #[test]
    fn a_capsule_mesh_is_closed_round_and_faces_out() {
        let mut scene = Scene::default();
        let c = Capsule {
            a: Vec3::new(1.0, 2.0, 3.0),
            b: Vec3::new(4.0, 6.0, 3.0),
            radius: 0.5,
            color: [1.0, 0.0, 0.0, 1.0],
        };
        scene.add_capsule(&c);
        let rows = 2 * CAPSULE_RINGS + 2;
        assert_eq!(scene.vertices.len() as u32, rows * (CAPSULE_SEGMENTS + 1));
        assert_eq!(
            scene.indices.len() as u32,
            (rows - 1) * CAPSULE_SEGMENTS * 6
        );
        let axis = (c.b - c.a).normalize();
        for v in &scene.vertices {
            let p = Vec3::from_array(v.position);
            // The nearest point of the bone's segment is exactly one radius away, along the normal.
            let t = (p - c.a).dot(axis).clamp(0.0, (c.b - c.a).length());
            let nearest = c.a + axis * t;
            assert!(((p - nearest).length() - c.radius).abs() < 1e-5);
            let n = Vec3::from_array(v.normal);
            assert!((n.length() - 1.0).abs() < 1e-5);
            assert!((p - nearest).normalize().dot(n) > 0.999);
        }
        // Every non-degenerate triangle winds counter-clockwise seen from outside.
        let mut checked = 0;
        for t in scene.indices.chunks(3) {
            let [a, b, d] = [t[0], t[1], t[2]].map(|i| scene.vertices[i as usize]);
            let (pa, pb, pd) = (
                Vec3::from_array(a.position),
                Vec3::from_array(b.position),
                Vec3::from_array(d.position),
            );
            let face = (pb - pa).cross(pd - pa);
            if face.length() < 1e-6 {
                continue; // the slivers at the poles
            }
            let normal = Vec3::from_array(a.normal)
                + Vec3::from_array(b.normal)
                + Vec3::from_array(d.normal);
            assert!(face.dot(normal) > 0.0);
            checked += 1;
        }
        assert!(checked > 100);
        let (lo, hi) = scene.bounds().unwrap();
        assert!((lo.x - 0.5).abs() < 0.02 && (hi.y - 6.5).abs() < 0.02);
    }

    #[test]
    fn strip_frames_are_even_and_include_both_ends() {
        assert_eq!(strip_frames(10, 20, 5), vec![10, 12, 15, 17, 19]);
        assert_eq!(strip_frames(0, 3, 5), vec![0, 1, 2]);
        assert_eq!(strip_frames(4, 5, 5), vec![4]);
        assert!(strip_frames(5, 5, 5).is_empty());
    }

    #[test]
    fn a_strip_runs_left_to_right_with_earlier_poses_faded() {
        let s = stick();
        // The stick walks along z while turning: the strip must undo both.
        let poses: Vec<Pose> = (0..30)
            .map(|f| {
                let mut p = s.rest_pose();
                p.translations[0] = DVec3::new(3.0, 0.0, f as f64);
                p.rotations[0] = DQuat::from_rotation_y(0.4);
                p
            })
            .collect();
        let motion = Motion::new(s, 1.0 / 30.0, poses).unwrap();
        let red = [1.0, 0.0, 0.0, 1.0];
        let style = StripStyle::default();
        let scene = strip_scene(&motion, 0, 30, red, &style);
        let per_pose = scene.vertices.len() / 5;
        assert_eq!(per_pose * 5, scene.vertices.len());
        let centres: Vec<f32> = scene
            .vertices
            .chunks(per_pose)
            .map(|c| c.iter().map(|v| v.position[0]).sum::<f32>() / per_pose as f32)
            .collect();
        // Each pose stands spacing * height = 4.2 units right of the one before.
        for (i, x) in centres.iter().enumerate() {
            assert!((x - 4.2 * i as f32).abs() < 1e-3, "{centres:?}");
        }
        let reds: Vec<f32> = scene
            .vertices
            .chunks(per_pose)
            .map(|c| c[0].color[1])
            .collect();
        // Green falls from the faded first pose to zero in the last, which is pure red.
        assert!(reds.windows(2).all(|w| w[1] < w[0]));
        let last = scene.vertices.last().unwrap().color;
        assert!(last.iter().zip(red).all(|(a, b)| (a - b).abs() < 1e-6));
    }

    #[test]
    fn an_orthographic_fit_keeps_the_box_inside_the_margin() {
        let bounds = (Vec3::new(-1.0, 0.0, -0.5), Vec3::new(9.0, 4.0, 0.5));
        let cam = fit_orthographic(bounds, strip_view_direction(), 400, 100, 0.1);
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for i in 0..8 {
            let p = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 9.0 },
                if i & 2 == 0 { 0.0 } else { 4.0 },
                if i & 4 == 0 { -0.5 } else { 0.5 },
            );
            let (x, y, z) = cam.to_pixels(p, 400, 100).unwrap();
            assert!((0.0..=1.0).contains(&z));
            (xmin, xmax, ymin, ymax) = (xmin.min(x), xmax.max(x), ymin.min(y), ymax.max(y));
        }
        // Fitted to the binding side with a 10 % margin, centred on the other.
        assert!(xmin >= 39.0 && xmax <= 361.0 && ymin >= 9.9 && ymax <= 90.1);
        assert!((xmin - 40.0).abs() < 0.5 || (ymin - 10.0).abs() < 0.5);
        assert!(((xmin + xmax) / 2.0 - 200.0).abs() < 0.5);
        assert!(((ymin + ymax) / 2.0 - 50.0).abs() < 0.5);
    }

    #[test]
    fn an_orbit_camera_sees_its_target_in_the_middle() {
        let orbit = Orbit {
            target: Vec3::new(1.0, 2.0, 3.0),
            yaw: 0.7,
            pitch: 0.3,
            distance: 50.0,
        };
        let cam = orbit.camera(640, 480);
        let (x, y, z) = cam.to_pixels(orbit.target, 640, 480).unwrap();
        assert!((x - 320.0).abs() < 1e-3 && (y - 240.0).abs() < 1e-3);
        assert!((0.0..1.0).contains(&z));
        // Up is up on screen.
        let (_, y_up, _) = cam.to_pixels(orbit.target + Vec3::Y, 640, 480).unwrap();
        assert!(y_up < y);
    }

    #[test]
    fn colours_convert_to_linear() {
        assert_eq!(srgb(255, 0, 0), [1.0, 0.0, 0.0, 1.0]);
        assert!((srgb(128, 128, 128)[0] - 0.2158).abs() < 1e-3);
        assert_ne!(class_color(0), class_color(1));
        assert_eq!(class_color(3), class_color(23));
    }
}
