//! The pose-distance table of section 4.1: `d(x_t, x_t')` for every pair of analysis frames, looked up
//! by the segment distance (Eq. 1), and its maximum `d_max` used by Eq. 4.

use rayon::prelude::*;

use super::features::PoseFeatures;

/// The pose distance of [`PoseFeatures::distance`] in single precision, laid out so that one row
/// of the table is a few vectorisable passes over flat arrays (one array per feature component).
///
/// The geodesic angle comes from the chord between the two unit quaternions, `c = |q_a - q_b|^2`
/// (or `|q_a + q_b|^2`, whichever is smaller, for the double cover): `theta = 4 asin(sqrt(c) / 2)`.
/// Unlike `acos` of the dot product, this keeps full relative precision for small angles.
pub struct RowKernel {
    frames: usize,
    /// Per compared joint: weight and the w, x, y, z arrays of its rotations.
    joints: Vec<(f32, [Vec<f32>; 4])>,
    /// Per velocity component: weight (already times the velocity weight) and values.
    linear: Vec<(f32, Vec<f32>)>,
}

impl RowKernel {
    /// Lays out the features.
    pub fn new(f: &PoseFeatures) -> Self {
        let c = f.weights.len();
        let n = f.frames;
        let joints = (0..c)
            .map(|k| {
                let comp = |get: fn(&glam::DQuat) -> f64| {
                    (0..n)
                        .map(|t| get(&f.rotations[t * c + k]) as f32)
                        .collect()
                };
                (
                    f.weights[k] as f32,
                    [comp(|q| q.w), comp(|q| q.x), comp(|q| q.y), comp(|q| q.z)],
                )
            })
            .collect();
        let mut linear = vec![(
            f.height_weight as f32,
            f.heights.iter().map(|&h| h as f32).collect(),
        )];
        for k in 0..c {
            for axis in 0..3 {
                linear.push((
                    (f.velocity_weight * f.weights[k]) as f32,
                    (0..n)
                        .map(|t| f.angular_velocities[t * c + k][axis] as f32)
                        .collect(),
                ));
            }
        }
        for axis in 0..3 {
            linear.push((
                (f.velocity_weight * f.root_velocity_weight) as f32,
                f.root_velocities.iter().map(|v| v[axis] as f32).collect(),
            ));
        }
        let d = f.bone_weights.len();
        for (k, &w) in f.bone_weights.iter().enumerate() {
            for (weight, values) in [(w, &f.bones), (f.velocity_weight * w, &f.bone_velocities)] {
                let component = |axis: usize| -> Vec<f32> {
                    (0..n).map(|t| values[t * d + k][axis] as f32).collect()
                };
                linear.extend([0, 1, 2].map(|axis| (weight as f32, component(axis))));
            }
        }
        linear.retain(|(w, _)| *w != 0.0);
        Self {
            frames: n,
            joints,
            linear,
        }
    }

    /// Writes `d(a, b)` into `row[b]` for every `b` in `from..frames`.
    pub fn fill_row(&self, a: usize, from: usize, row: &mut [f32]) {
        self.fill_row_against(self, a, from, row);
    }

    /// Writes the distance between frame `a` of these features and frame `b` of `other` (laid
    /// out from features of the same skeleton and parameters) into `row[b]`, for `b` in
    /// `from..frames`.
    pub fn fill_row_against(&self, other: &RowKernel, a: usize, from: usize, row: &mut [f32]) {
        self.fill_range_against(other, a, from..other.frames, &mut row[from..other.frames]);
    }

    /// The kernel of frames `frames` only, in that order (their distances to any frame are those
    /// of this kernel, bit for bit).
    pub fn gather(&self, frames: &[usize]) -> RowKernel {
        let pick = |v: &[f32]| frames.iter().map(|&f| v[f]).collect::<Vec<f32>>();
        RowKernel {
            frames: frames.len(),
            joints: self
                .joints
                .iter()
                .map(|(w, [a, b, c, d])| (*w, [pick(a), pick(b), pick(c), pick(d)]))
                .collect(),
            linear: self.linear.iter().map(|(w, v)| (*w, pick(v))).collect(),
        }
    }

    /// The number of frames laid out.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Writes the distance between frame `a` of these features and frame `b` of `other` into
    /// `out[b - range.start]`, for every `b` in `range` (`out` holds `range.len()` values).
    pub fn fill_range_against(
        &self,
        other: &RowKernel,
        a: usize,
        range: std::ops::Range<usize>,
        out: &mut [f32],
    ) {
        let from = range.start;
        let out = &mut out[..range.len()];
        out.fill(0.0);
        for ((w, [aw, ax, ay, az]), (_, [qw, qx, qy, qz])) in self.joints.iter().zip(&other.joints)
        {
            let (aw, ax, ay, az) = (aw[a], ax[a], ay[a], az[a]);
            let parts = qw[from..]
                .iter()
                .zip(&qx[from..])
                .zip(&qy[from..])
                .zip(&qz[from..]);
            for (o, (((bw, bx), by), bz)) in out.iter_mut().zip(parts) {
                let (dw, dx, dy, dz) = (aw - bw, ax - bx, ay - by, az - bz);
                let chord = dw * dw + dx * dx + dy * dy + dz * dz;
                let chord = chord.min(4.0 - chord).max(0.0);
                let angle = 4.0 * asin_unit(0.5 * chord.sqrt());
                *o += w * (angle * angle);
            }
        }
        for ((w, mine), (_, values)) in self.linear.iter().zip(&other.linear) {
            let va = mine[a];
            for (o, vb) in out.iter_mut().zip(&values[from..]) {
                let d = va - vb;
                *o += w * (d * d);
            }
        }
    }
}

/// `asin(y)` for `y` in `[0, 1]`, single precision (Cephes `asinf`, relative error about 1e-7),
/// written without calls or branches so that loops over it vectorise.
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes's published coefficients, kept as printed.
fn asin_unit(y: f32) -> f32 {
    let big = y > 0.5;
    let z = if big { 0.5 * (1.0 - y) } else { y * y };
    let x = if big { z.sqrt() } else { y };
    let p = ((((4.216_32e-2 * z + 2.418_131_1e-2) * z + 4.547_002_6e-2) * z + 7.495_300_3e-2) * z
        + 1.666_675_2e-1)
        * z
        * x
        + x;
    if big {
        std::f32::consts::FRAC_PI_2 - 2.0 * p
    } else {
        p
    }
}

/// For every position `k` of `values`, the least value within `radius` of it (clipped at the
/// ends): van Herk / Gil-Werman minima over blocks of the window's width, `O(len)` whatever the
/// radius.
pub fn sliding_min(values: &[f32], radius: usize) -> Vec<f32> {
    let n = values.len();
    let width = 2 * radius + 1;
    let padded = n + 2 * radius;
    let mut pad = vec![f32::INFINITY; padded];
    pad[radius..radius + n].copy_from_slice(values);
    let (mut from_left, mut from_right) = (vec![0f32; padded], vec![0f32; padded]);
    for start in (0..padded).step_by(width) {
        let end = (start + width).min(padded);
        let mut m = f32::INFINITY;
        for k in start..end {
            m = m.min(pad[k]);
            from_left[k] = m;
        }
        let mut m = f32::INFINITY;
        for k in (start..end).rev() {
            m = m.min(pad[k]);
            from_right[k] = m;
        }
    }
    (0..n)
        .map(|k| from_right[k].min(from_left[k + 2 * radius]))
        .collect()
}

/// A dense, symmetric table of pose distances.
///
/// # Invariants
/// `values.len() == frames * frames`, `values[a * frames + b] == values[b * frames + a]`, the
/// diagonal is zero, and `d_max` is the largest value (0 for a single frame).
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceTable {
    frames: usize,
    values: Vec<f32>,
    d_max: f64,
}

impl DistanceTable {
    /// Builds the table the straightforward way: every ordered pair, one thread.
    pub fn build_reference(features: &PoseFeatures) -> Self {
        let kernel = RowKernel::new(features);
        let n = features.frames;
        let mut values = vec![0f32; n * n];
        for (a, row) in values.chunks_mut(n.max(1)).enumerate() {
            kernel.fill_row(a, 0, row);
        }
        Self::wrap(n, values)
    }

    /// Builds the table in parallel, computing each unordered pair once and mirroring it. Equal to
    /// [`DistanceTable::build_reference`] to the last bit, because the kernel is symmetric to the
    /// last bit (every term is a square of a difference, added in a fixed order).
    pub fn build_parallel(features: &PoseFeatures) -> Self {
        Self::build_between(features, features)
    }

    /// The table of distances from the frames of `a` to the frames of `b`, for a `b` such that
    /// `d(a_i, b_j) = d(a_j, b_i)`, as when `b` is the mirror image of `a`: each unordered pair is
    /// computed once, in parallel, with `i <= j`, and mirrored. (The diagonal is computed too:
    /// a pose and its mirror image are not at distance zero.)
    pub fn build_between(a: &PoseFeatures, b: &PoseFeatures) -> Self {
        Self::build_between_reporting(a, b, &|_| true).unwrap_or_else(|| Self::wrap(0, Vec::new()))
    }

    /// [`DistanceTable::build_between`], calling `progress` with the fraction of the work done
    /// (0 to 1) about a hundred times along the way, from the worker threads. When `progress`
    /// answers `false` the build stops (the rows still to fill are skipped) and gives `None`.
    pub fn build_between_reporting(
        a: &PoseFeatures,
        b: &PoseFeatures,
        progress: &(dyn Fn(f64) -> bool + Sync),
    ) -> Option<Self> {
        let (ka, kb) = (RowKernel::new(a), RowKernel::new(b));
        let same = std::ptr::eq(a, b);
        let n = a.frames;
        let mut values = vec![0f32; n * n];
        // Row i costs n - i pair distances; report by pairs done, not rows.
        let total = (n * (n + 1) / 2).max(1);
        let step = (total / 100).max(1);
        let done = std::sync::atomic::AtomicUsize::new(0);
        let stop = std::sync::atomic::AtomicBool::new(false);
        values
            .par_chunks_mut(n.max(1))
            .enumerate()
            .for_each(|(i, row)| {
                if stop.load(std::sync::atomic::Ordering::Relaxed) {
                    return;
                }
                // A table of a against itself has a zero diagonal; skip computing it.
                let from = if same { i + 1 } else { i };
                ka.fill_row_against(&kb, i, from, row);
                let before = done.fetch_add(n - i, std::sync::atomic::Ordering::Relaxed);
                if (before + n - i) / step != before / step
                    && !progress((before + n - i) as f64 / total as f64)
                {
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            });
        if stop.into_inner() {
            return None;
        }
        // Mirror the upper triangle in blocks, so both sides stay in cache.
        const BLOCK: usize = 64;
        for ab in (0..n).step_by(BLOCK) {
            for bb in (ab..n).step_by(BLOCK) {
                for i in ab..(ab + BLOCK).min(n) {
                    for j in bb.max(i + 1)..(bb + BLOCK).min(n) {
                        values[j * n + i] = values[i * n + j];
                    }
                }
            }
        }
        Some(Self::wrap(n, values))
    }

    /// Wraps precomputed values (row-major, `frames` by `frames`); `None` unless there are exactly
    /// `frames * frames` finite, non-negative values, symmetric with a zero diagonal.
    pub fn from_values(frames: usize, values: Vec<f32>) -> Option<Self> {
        let valid = values.len() == frames * frames
            && values.iter().all(|v| v.is_finite() && *v >= 0.0)
            && (0..frames).all(|a| {
                values[a * frames + a] == 0.0
                    && (a + 1..frames).all(|b| values[a * frames + b] == values[b * frames + a])
            });
        valid.then(|| Self::wrap(frames, values))
    }

    pub(crate) fn wrap(frames: usize, values: Vec<f32>) -> Self {
        let d_max = values.iter().fold(0f32, |m, &v| m.max(v)) as f64;
        Self {
            frames,
            values,
            d_max,
        }
    }

    /// The table of *pose contexts*: the distance between frames `i` and `j` becomes the set
    /// (chamfer) distance between the poses within `half` frames of `i` and those within `half`
    /// frames of `j` (windows clipped at the capture's ends):
    ///
    /// `D(i, j) = ½ (mean over a near i of min over b near j of d(a, b) + the same from j)`.
    ///
    /// A frame is then judged with the movement around it, whatever its phase: the top of a toe
    /// touch no longer matches the top of an arm circle. For a symmetric `d` (every table here,
    /// the mirrored one included) the result is symmetric; the diagonal of a table with a zero
    /// diagonal stays zero. The work is split into rows and fixed blocks of rows, each summed in
    /// a fixed order, so the result does not depend on the thread count. `O(frames²)` whatever
    /// the window.
    pub fn in_context(self, half: usize) -> DistanceTable {
        /// Rows of the one-way table one task fills, sliding its window sum down them.
        const ROWS: usize = 64;
        let n = self.frames;
        if half == 0 || n == 0 {
            return self;
        }
        let zero_diagonal: Vec<bool> = (0..n).map(|i| self.values[i * n + i] == 0.0).collect();
        // near[a * n + j] = min over b within `half` of j of d(a, b): a sliding minimum along each
        // row, O(n) per row whatever the width.
        let mut near = vec![0f32; n * n];
        near.par_chunks_mut(n).enumerate().for_each(|(a, out)| {
            out.copy_from_slice(&sliding_min(&self.values[a * n..][..n], half));
        });
        drop(self.values);
        // one_way[i * n + j] = mean over a within `half` of i of near[a * n + j]: a window sum
        // slid down the rows, in fixed blocks of rows (so the sums do not depend on the thread
        // count), in double precision.
        let mut one_way = vec![0f32; n * n];
        one_way
            .par_chunks_mut(n * ROWS)
            .enumerate()
            .for_each(|(block, out)| {
                let first = block * ROWS;
                let mut sum = vec![0f64; n];
                let add = |sum: &mut [f64], a: usize, sign: f64| {
                    for (s, v) in sum.iter_mut().zip(&near[a * n..][..n]) {
                        *s += sign * *v as f64;
                    }
                };
                let (mut lo, mut hi) = (first.saturating_sub(half), first.saturating_sub(half));
                for (r, row) in out.chunks_mut(n).enumerate() {
                    let i = first + r;
                    let (want_lo, want_hi) = (i.saturating_sub(half), (i + half + 1).min(n));
                    while hi < want_hi {
                        add(&mut sum, hi, 1.0);
                        hi += 1;
                    }
                    while lo < want_lo {
                        add(&mut sum, lo, -1.0);
                        lo += 1;
                    }
                    let count = (hi - lo) as f64;
                    for (o, s) in row.iter_mut().zip(&sum) {
                        *o = (*s / count) as f32;
                    }
                }
            });
        drop(near);
        // D(i, j) = ½ (one_way(i, j) + one_way(j, i)), both halves from the one value, so the
        // table is symmetric to the bit.
        // In blocks, so that both sides stay in cache.
        const BLOCK: usize = 64;
        let mut values = one_way;
        for ib in (0..n).step_by(BLOCK) {
            for jb in (ib..n).step_by(BLOCK) {
                for i in ib..(ib + BLOCK).min(n) {
                    for j in jb.max(i + 1)..(jb + BLOCK).min(n) {
                        let v = 0.5 * (values[i * n + j] + values[j * n + i]);
                        values[i * n + j] = v;
                        values[j * n + i] = v;
                    }
                }
            }
        }
        for (i, &zero) in zero_diagonal.iter().enumerate() {
            if zero {
                values[i * n + i] = 0.0;
            }
        }
        Self::wrap(n, values)
    }

    /// The number of analysis frames.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The distance between frames `a` and `b`.
    #[inline]
    pub fn get(&self, a: usize, b: usize) -> f64 {
        self.values[a * self.frames + b] as f64
    }

    /// One row of the table: the distances from frame `a` to every frame.
    #[inline]
    pub fn row(&self, a: usize) -> &[f32] {
        &self.values[a * self.frames..][..self.frames]
    }

    /// The largest pose distance, `d_max` of Eq. 4.
    pub fn d_max(&self) -> f64 {
        self.d_max
    }

    /// The memory the table holds, in bytes.
    pub fn size_bytes(&self) -> usize {
        self.values.len() * std::mem::size_of::<f32>()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn asin_matches_std() {
        let mut worst = 0f64;
        for i in 0..=10_000 {
            let y = i as f32 / 10_000.0;
            let exact = (y as f64).asin();
            let err = (asin_unit(y) as f64 - exact).abs() / exact.max(1e-30);
            worst = worst.max(if y == 0.0 {
                asin_unit(0.0).abs() as f64
            } else {
                err
            });
        }
        assert!(worst < 5e-7, "worst relative error {worst}");
    }

    /// A symmetric table with a zero diagonal from points on a line, `|x_a - x_b|`.
    pub(crate) fn line_table(xs: &[f32]) -> DistanceTable {
        let n = xs.len();
        let values = (0..n * n).map(|k| (xs[k / n] - xs[k % n]).abs()).collect();
        DistanceTable::from_values(n, values).unwrap()
    }

    #[test]
    fn context_table_is_the_set_distance_of_windows() {
        // Frames that zigzag, so that windows differ from single frames.
        let xs: Vec<f32> = (0..23)
            .map(|i| ((i * 7919) % 13) as f32 * 0.5 + (i / 8) as f32 * 3.0)
            .collect();
        let table = line_table(&xs);
        let n = xs.len();
        for half in [1usize, 3, 30] {
            let ctx = table.clone().in_context(half);
            let window = |f: usize| f.saturating_sub(half)..(f + half + 1).min(n);
            let one_way = |i: usize, j: usize| {
                let w = window(i);
                let sum: f64 = w
                    .clone()
                    .map(|a| {
                        window(j)
                            .map(|b| table.get(a, b))
                            .fold(f64::INFINITY, f64::min)
                    })
                    .sum();
                sum / w.len() as f64
            };
            for i in 0..n {
                for j in 0..n {
                    let want = 0.5 * (one_way(i, j) + one_way(j, i));
                    let got = ctx.get(i, j);
                    assert!(
                        (got - want).abs() < 1e-5,
                        "half {half} ({i}, {j}): {got} vs {want}"
                    );
                    assert_eq!(ctx.get(i, j), ctx.get(j, i));
                }
                assert_eq!(ctx.get(i, i), 0.0);
            }
            assert!(ctx.d_max() <= table.d_max());
        }
        // A window wider than the capture makes every frame alike.
        assert_eq!(table.clone().in_context(n).d_max(), 0.0);
        assert_eq!(table.clone().in_context(0), table);
    }
}
