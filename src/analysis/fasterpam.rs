//! FasterPAM: k-medoids by eager swaps, with the BUILD initialisation of PAM.
//!
//! Implemented from E. Schubert and P. J. Rousseeuw, "Faster k-Medoids Clustering: Improving the
//! PAM, CLARA, and CLARANS Algorithms" (SISAP 2019) and "Fast and eager k-medoids clustering: O(k)
//! runtime improvement of the PAM, CLARA, and CLARANS algorithms" (Information Systems 101, 2021).
//!
//! # The swap step (FastPAM1 decomposition, section 3 of the 2021 paper)
//!
//! For every item `o` the search keeps its nearest medoid `n(o)` at distance `dn(o)` and its
//! second-nearest `s(o)` at `ds(o)`. The *removal loss* of cluster `i` is what the cost rises by
//! when its medoid leaves and its members fall back to their second-nearest medoid:
//! `R_i = Σ_{o : n(o) = i} (ds(o) - dn(o))`. The change in total deviation of swapping medoid `i`
//! out for the non-medoid `x` is then `ΔTD(i, x) = R_i + ΔTD* + C_i`, where the shared part
//! `ΔTD* = Σ_o min(d(o, x) - dn(o), 0)` counts every item that `x` would take over, and the
//! correction `C_i` collects, for the members `o` of cluster `i` only,
//! - `dn(o) - ds(o)` when `d(o, x) < dn(o)` (they move to `x`, not to their second medoid), and
//! - `d(o, x) - ds(o)` when `dn(o) <= d(o, x) < ds(o)` (`x` is nearer than their second medoid).
//!
//! One scan over the items thus gives the change for all `k` medoids at once: the best swap for `x`
//! costs `O(n)` distance look-ups and `O(n + k)` arithmetic instead of PAM's `O(n k)`.
//!
//! # Eager swapping (FasterPAM, section 4 of the 2021 paper)
//!
//! The candidates `x` are visited in index order, pass after pass. As soon as the best swap for the
//! current `x` lowers the cost, it is made (rather than first searching all `k (n - k)` pairs for
//! the best one), and the caches and removal losses are brought up to date in `O(n)` distance
//! look-ups (plus `O(k)` for each item that lost its second-nearest medoid). The search ends when
//! it comes back to the last swapped item without another swap, which means every candidate has
//! been tried against the current medoids, or after `max_iter` passes.
//!
//! # BUILD (Kaufman and Rousseeuw's PAM, section 2 of the 2021 paper)
//!
//! The first medoid is the item with the least total distance to all others; every further medoid
//! is the non-medoid that lowers the total deviation most. This costs `O(n² k)` distance look-ups.
//!
//! Everything here is deterministic: candidates are tried in index order and every tie goes to the
//! lower index.

use super::kmedoids::Clustering;

/// A swap is made only if it lowers the cost by more than this fraction of the current cost, so
/// rounding noise on exact ties can never make the search cycle.
const REL_EPS: f64 = 1e-12;

/// Greedy PAM BUILD: `min(k, n)` distinct initial medoids for `n` items under the dissimilarity
/// `d`, in the order they were chosen.
///
/// The first is the item with the least total distance to all items; each next one is the
/// non-medoid whose addition gives the least total distance of every item to its nearest medoid.
/// Ties go to the lower index. Costs `n²` calls of `d`, `O(n² k)` arithmetic and `n²` numbers of
/// memory; `k = 0` or `n = 0` gives no medoids.
pub fn build_init(n: usize, k: usize, d: &impl Fn(usize, usize) -> f64) -> Vec<usize> {
    let k = k.min(n);
    let mut medoids = Vec::with_capacity(k);
    let mut is_medoid = vec![false; n];
    // The distance of each item to its nearest chosen medoid; infinite before the first.
    let mut nearest = vec![f64::INFINITY; n];
    // Each item's distance to every candidate, looked up once rather than once per medoid
    // chosen: row `o` holds `d(o, c)` for every `c`.
    let mut table = Vec::with_capacity(n * n);
    for o in 0..n {
        table.extend((0..n).map(|c| d(o, c)));
    }
    // `totals[c]` is the total distance with `c` added. Every candidate's total is summed over
    // the items in index order, as a sum per candidate would be, but the candidates' sums run
    // side by side (items outer, candidates inner): the additions for one item do not wait for
    // each other, and the totals come out the same, bit for bit.
    let mut totals = vec![0.0; n];
    while medoids.len() < k {
        totals.iter_mut().for_each(|t| *t = 0.0);
        for (row, &near) in table.chunks_exact(n).zip(&nearest) {
            for (total, &dist) in totals.iter_mut().zip(row) {
                *total += near.min(dist);
            }
        }
        let mut best: Option<(f64, usize)> = None;
        for c in (0..n).filter(|&c| !is_medoid[c]) {
            if best.is_none_or(|(b, _)| totals[c] < b) {
                best = Some((totals[c], c));
            }
        }
        let Some((_, c)) = best else { break };
        medoids.push(c);
        is_medoid[c] = true;
        for (near, row) in nearest.iter_mut().zip(table.chunks_exact(n)) {
            *near = near.min(row[c]);
        }
    }
    medoids
}

/// FasterPAM from the initial medoids `init` over `n` items under the symmetric dissimilarity `d`
/// (with `d(i, i) = 0`), for at most `max_iter` passes over the candidates.
///
/// `k` is clamped to `1..=n`. `init` should hold `k` distinct indices below `n`; entries out of
/// range or repeated are dropped, and missing medoids are filled with the lowest unused indices,
/// so any input gives a valid start. When `k >= n` every item is its own medoid (`0..n`, cost 0,
/// no passes); `n = 0` gives an empty clustering.
///
/// In the result, `medoids[c]` is the medoid of cluster `c` (cluster `c` keeps the slot of the
/// initial medoid it replaced), `assignment[i]` is the cluster of the nearest medoid of item `i`
/// (ties to the lower cluster, and a medoid always in its own cluster), `cost` is the sum of each
/// item's distance to its medoid, and `iterations` counts the passes begun (the last one may stop
/// early at the item of the last swap, once every candidate has been tried since).
///
/// Each pass costs `O(n²)` calls of `d` and `O(n (n + k))` arithmetic, plus `O(n)` calls of `d`
/// (and `O(k)` more per item that lost its second-nearest medoid) for each swap made.
pub fn fasterpam(
    n: usize,
    k: usize,
    d: &impl Fn(usize, usize) -> f64,
    init: &[usize],
    max_iter: usize,
) -> Clustering {
    if n == 0 {
        return Clustering {
            medoids: Vec::new(),
            assignment: Vec::new(),
            cost: 0.0,
            iterations: 0,
        };
    }
    let k = k.clamp(1, n);
    if k == n {
        return finish((0..n).collect(), n, d, 0);
    }
    let mut search = Search::new(n, sanitize(n, k, init), d);
    let mut iterations = 0;
    if max_iter > 0 {
        iterations = 1;
        let mut dist_x = vec![0.0; n];
        let mut last_swap: Option<usize> = None;
        let mut swapped_this_pass = false;
        let mut x = 0;
        loop {
            if search.cost <= 0.0 {
                // Dissimilarities are never negative, so a zero cost cannot be lowered.
                break;
            }
            if !search.is_medoid[x] {
                for (o, dx) in dist_x.iter_mut().enumerate() {
                    *dx = d(o, x);
                }
                let (delta, i) = search.best_swap(&dist_x);
                if delta < -REL_EPS * search.cost {
                    search.swap(i, x, &dist_x);
                    last_swap = Some(x);
                    swapped_this_pass = true;
                }
            }
            x += 1;
            if x == n {
                if !swapped_this_pass || iterations >= max_iter {
                    break;
                }
                x = 0;
                if last_swap == Some(0) {
                    break;
                }
                iterations += 1;
                swapped_this_pass = false;
            } else if last_swap == Some(x) {
                break;
            }
        }
    }
    finish(search.medoids, n, d, iterations)
}

/// `k` distinct medoids below `n`: the valid entries of `init` in order, then the lowest unused
/// indices.
fn sanitize(n: usize, k: usize, init: &[usize]) -> Vec<usize> {
    let mut used = vec![false; n];
    let mut medoids = Vec::with_capacity(k);
    for &m in init {
        if medoids.len() == k {
            break;
        }
        if m < n && !used[m] {
            used[m] = true;
            medoids.push(m);
        }
    }
    for (m, taken) in used.iter().enumerate() {
        if medoids.len() == k {
            break;
        }
        if !taken {
            medoids.push(m);
        }
    }
    medoids
}

/// The clustering of `n` items by `medoids`: nearest medoid, ties to the lower cluster, medoids
/// in their own cluster.
fn finish(
    medoids: Vec<usize>,
    n: usize,
    d: &impl Fn(usize, usize) -> f64,
    iterations: usize,
) -> Clustering {
    super::kmedoids::clustering_for(medoids, n, d, iterations)
}

/// The nearest and second-nearest medoid of one item, as cluster indices.
#[derive(Clone, Copy, Debug)]
struct Near {
    /// The cluster of the nearest medoid.
    nearest: usize,
    /// The distance to it.
    d_nearest: f64,
    /// The cluster of the second-nearest medoid (meaningless when `k = 1`).
    second: usize,
    /// The distance to it (infinite when `k = 1`).
    d_second: f64,
}

/// The state of the swap search: the medoids, each item's two nearest medoids and each cluster's
/// removal loss.
struct Search<'a, D> {
    /// The dissimilarity.
    d: &'a D,
    /// The medoid of each cluster.
    medoids: Vec<usize>,
    /// Whether each item is a medoid.
    is_medoid: Vec<bool>,
    /// Each item's nearest and second-nearest medoid.
    near: Vec<Near>,
    /// `R_i`, the cost increase of removing the medoid of cluster `i` (module docs).
    removal: Vec<f64>,
    /// The current total deviation, `Σ dn(o)`.
    cost: f64,
    /// Room for [`Search::best_swap`]'s changes per cluster, kept from one candidate to the next.
    deltas: Vec<f64>,
}

impl<'a, D: Fn(usize, usize) -> f64> Search<'a, D> {
    /// Caches for `medoids` (`1 <= medoids.len() < n`, all distinct and below `n`).
    fn new(n: usize, medoids: Vec<usize>, d: &'a D) -> Self {
        let mut is_medoid = vec![false; n];
        for &m in &medoids {
            is_medoid[m] = true;
        }
        let mut search = Self {
            d,
            near: Vec::with_capacity(n),
            is_medoid,
            removal: vec![0.0; medoids.len()],
            medoids,
            cost: 0.0,
            deltas: Vec::new(),
        };
        search.near = (0..n).map(|o| search.scan(o)).collect();
        search.update_losses();
        search
    }

    /// The two nearest medoids of `o` by a full scan, ties to the lower cluster.
    fn scan(&self, o: usize) -> Near {
        let mut near = Near {
            nearest: 0,
            d_nearest: f64::INFINITY,
            second: 0,
            d_second: f64::INFINITY,
        };
        for (c, &m) in self.medoids.iter().enumerate() {
            let dist = (self.d)(o, m);
            if dist < near.d_nearest {
                near.second = near.nearest;
                near.d_second = near.d_nearest;
                near.nearest = c;
                near.d_nearest = dist;
            } else if dist < near.d_second {
                near.second = c;
                near.d_second = dist;
            }
        }
        near
    }

    /// The nearest medoid of `o` other than cluster `skip`, ties to the lower cluster.
    fn nearest_except(&self, o: usize, skip: usize) -> (usize, f64) {
        let mut best = (skip, f64::INFINITY);
        for (c, &m) in self.medoids.iter().enumerate() {
            if c != skip {
                let dist = (self.d)(o, m);
                if dist < best.1 {
                    best = (c, dist);
                }
            }
        }
        best
    }

    /// Recomputes the removal losses and the cost from the caches, in `O(n + k)`.
    fn update_losses(&mut self) {
        self.removal.iter_mut().for_each(|r| *r = 0.0);
        self.cost = 0.0;
        for near in &self.near {
            self.cost += near.d_nearest;
            if self.medoids.len() > 1 {
                self.removal[near.nearest] += near.d_second - near.d_nearest;
            }
        }
    }

    /// The best swap of the non-medoid `x` (with `dist_x[o] = d(o, x)`): the change in cost and
    /// the cluster whose medoid `x` replaces, ties to the lower cluster.
    fn best_swap(&mut self, dist_x: &[f64]) -> (f64, usize) {
        if self.medoids.len() == 1 {
            // With one medoid the swap replaces it outright; there is no second medoid to fall
            // back to, so the removal loss would be infinite and the decomposition undefined.
            let delta = self
                .near
                .iter()
                .zip(dist_x)
                .map(|(near, &dx)| dx - near.d_nearest)
                .sum();
            return (delta, 0);
        }
        let mut delta = std::mem::take(&mut self.deltas);
        delta.clear();
        delta.extend_from_slice(&self.removal);
        let mut shared = 0.0;
        for (near, &dx) in self.near.iter().zip(dist_x) {
            if dx < near.d_nearest {
                shared += dx - near.d_nearest;
                delta[near.nearest] += near.d_nearest - near.d_second;
            } else if dx < near.d_second {
                delta[near.nearest] += dx - near.d_second;
            }
        }
        // Changes equal up to rounding count as tied (the decomposition sums them in different
        // orders per cluster), and ties go to the lower cluster.
        let least = delta.iter().copied().fold(f64::INFINITY, f64::min);
        let tolerance = REL_EPS * self.cost;
        let i = delta
            .iter()
            .position(|&change| change <= least + tolerance)
            .unwrap_or(0);
        let best = (delta[i] + shared, i);
        self.deltas = delta;
        best
    }

    /// Makes the non-medoid `x` the medoid of cluster `i` and brings the caches up to date.
    fn swap(&mut self, i: usize, x: usize, dist_x: &[f64]) {
        self.is_medoid[self.medoids[i]] = false;
        self.is_medoid[x] = true;
        self.medoids[i] = x;
        let single = self.medoids.len() == 1;
        for (o, &dx) in dist_x.iter().enumerate() {
            let mut near = self.near[o];
            if single {
                near.d_nearest = dx;
            } else if near.nearest == i {
                if dx <= near.d_second {
                    // Every other medoid is at least `d_second` away: `x` is the nearest.
                    near.d_nearest = dx;
                } else {
                    // The old second-nearest is now the nearest; the second needs a scan.
                    near.nearest = near.second;
                    near.d_nearest = near.d_second;
                    (near.second, near.d_second) = self.nearest_except(o, near.nearest);
                }
            } else if dx < near.d_nearest {
                near.second = near.nearest;
                near.d_second = near.d_nearest;
                near.nearest = i;
                near.d_nearest = dx;
            } else if near.second == i {
                if dx <= near.d_second {
                    // Every medoid but the nearest is at least the old `d_second` away.
                    near.d_second = dx;
                } else {
                    (near.second, near.d_second) = self.nearest_except(o, near.nearest);
                }
            } else if dx < near.d_second {
                near.second = i;
                near.d_second = dx;
            }
            self.near[o] = near;
        }
        self.update_losses();
    }
}

#[cfg(test)]
mod tests {
    use super::super::kmedoids;
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn line(points: &[f64]) -> impl Fn(usize, usize) -> f64 + '_ {
        move |i, j| (points[i] - points[j]).abs()
    }

    /// A symmetric dissimilarity matrix with a zero diagonal, as a closure.
    fn matrix(m: &[Vec<f64>]) -> impl Fn(usize, usize) -> f64 + '_ {
        move |i, j| m[i][j]
    }

    /// Random 2-D points, Euclidean distances.
    fn random_points(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec<f64>> {
        let p: Vec<(f64, f64)> = (0..n)
            .map(|_| (rng.random::<f64>(), rng.random::<f64>()))
            .collect();
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| ((p[i].0 - p[j].0).powi(2) + (p[i].1 - p[j].1).powi(2)).sqrt())
                    .collect()
            })
            .collect()
    }

    /// Random symmetric dissimilarities, small positive integers so that ties are common (not
    /// always a metric).
    fn random_ties(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vec<f64>> {
        let mut m = vec![vec![0.0; n]; n];
        // Draw the lower triangle row by row, then mirror it.
        let lower: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..i).map(|_| rng.random_range(1..5) as f64).collect())
            .collect();
        for (i, row) in lower.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                m[i][j] = v;
                m[j][i] = v;
            }
        }
        m
    }

    fn cost_of(n: usize, medoids: &[usize], d: &impl Fn(usize, usize) -> f64) -> f64 {
        (0..n)
            .map(|o| {
                medoids
                    .iter()
                    .map(|&m| d(o, m))
                    .fold(f64::INFINITY, f64::min)
            })
            .sum()
    }

    /// The best cost over all `k`-subsets of `0..n`.
    fn brute_force(n: usize, k: usize, d: &impl Fn(usize, usize) -> f64) -> f64 {
        fn rec(
            start: usize,
            n: usize,
            k: usize,
            chosen: &mut Vec<usize>,
            d: &impl Fn(usize, usize) -> f64,
        ) -> f64 {
            if chosen.len() == k {
                return cost_of(n, chosen, d);
            }
            let mut best = f64::INFINITY;
            for m in start..n {
                chosen.push(m);
                best = best.min(rec(m + 1, n, k, chosen, d));
                chosen.pop();
            }
            best
        }
        rec(0, n, k, &mut Vec::new(), d)
    }

    /// Asserts that no single swap of a medoid for a non-medoid lowers the cost.
    fn assert_local_optimum(n: usize, c: &Clustering, d: &impl Fn(usize, usize) -> f64) {
        for i in 0..c.medoids.len() {
            for x in (0..n).filter(|x| !c.medoids.contains(x)) {
                let mut m = c.medoids.clone();
                m[i] = x;
                let swapped = cost_of(n, &m, d);
                assert!(
                    swapped >= c.cost - 1e-9 * c.cost.max(1.0),
                    "swapping {} for {x} gives {swapped} < {}",
                    c.medoids[i],
                    c.cost
                );
            }
        }
    }

    /// The clustering's fields agree with its medoids.
    fn assert_consistent(n: usize, c: &Clustering, d: &impl Fn(usize, usize) -> f64) {
        assert_eq!(c.assignment.len(), n);
        for (cluster, &m) in c.medoids.iter().enumerate() {
            assert_eq!(c.assignment[m], cluster);
        }
        let cost: f64 = (0..n).map(|o| d(o, c.medoids[c.assignment[o]])).sum();
        assert!((cost - c.cost).abs() <= 1e-12 * cost.max(1.0));
        assert!((cost - cost_of(n, &c.medoids, d)).abs() <= 1e-12 * cost.max(1.0));
    }

    #[test]
    fn fasterpam_by_hand_from_first_items() {
        // Points 0, 1, 2, 10, 11 with K = 2 from medoids [0, 1]: cost 0 + 0 + 1 + 9 + 10 = 20;
        // removal losses R = [1, 4].
        // Pass 1, x = 2 (items 0, 1 are medoids): items 2, 3, 4 move to x: shared -3, and the
        //   corrections to cluster 1 are -1 each: ΔTD = [1 - 3, 4 - 3 - 3] = [-2, -2]; the tie
        //   goes to cluster 0: medoids [2, 1], cost 18, R = [3, 2].
        // x = 3: items 3, 4 move (shared -8 - 8), corrections -1, -1 to cluster 0:
        //   ΔTD = [3 - 2 - 16, 2 - 16] = [-15, -14]: medoids [3, 1], cost 3, R = [18, 25].
        // x = 4: item 3 gets -8, item 4 -9 on cluster 0, shared -1: ΔTD = [0, 24]: no swap.
        // Pass 2: x = 0 gives [17, 1], x = 2 gives [15, 1]; x = 3 was the last swap: stop.
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        let c = fasterpam(5, 2, &line(&p), &[0, 1], 100);
        assert_eq!(c.medoids, vec![3, 1]);
        assert_eq!(c.assignment, vec![1, 1, 1, 0, 0]);
        assert_eq!(c.cost, 3.0);
        assert_eq!(c.iterations, 2);
    }

    #[test]
    fn build_by_hand() {
        // Totals to all items: 24, 21, 20, 28, 31: the first medoid is item 2. With item 2 chosen
        // (distances 2, 1, 0, 8, 9), adding item 0, 1, 3 or 4 gives 18, 18, 4, 4: item 3 wins the
        // tie.
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        assert_eq!(build_init(5, 2, &line(&p)), vec![2, 3]);
        assert_eq!(build_init(5, 1, &line(&p)), vec![2]);
        assert_eq!(build_init(5, 9, &line(&p)).len(), 5);
        assert_eq!(build_init(5, 0, &line(&p)), Vec::<usize>::new());
        assert_eq!(build_init(0, 3, &line(&p)), Vec::<usize>::new());
    }

    /// BUILD as its definition reads: one candidate's total at a time, each summed over the
    /// items in index order.
    fn build_one_at_a_time(n: usize, k: usize, d: &impl Fn(usize, usize) -> f64) -> Vec<usize> {
        let mut medoids = Vec::new();
        let mut nearest = vec![f64::INFINITY; n];
        while medoids.len() < k.min(n) {
            let mut best: Option<(f64, usize)> = None;
            for c in (0..n).filter(|c| !medoids.contains(c)) {
                let total: f64 = (0..n).map(|o| nearest[o].min(d(o, c))).sum();
                if best.is_none_or(|(b, _)| total < b) {
                    best = Some((total, c));
                }
            }
            let Some((_, c)) = best else { break };
            medoids.push(c);
            for (o, near) in nearest.iter_mut().enumerate() {
                *near = near.min(d(o, c));
            }
        }
        medoids
    }

    #[test]
    fn build_sums_side_by_side_choose_as_one_at_a_time() {
        // The totals are summed in the same order, so the same medoids come out, ties included:
        // on random points, on whole-number ties and on ties in tenths.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for round in 0..300 {
            let n = rng.random_range(1..40);
            let k = rng.random_range(0..=n.min(12));
            let m = match round % 3 {
                0 => random_points(&mut rng, n),
                1 => random_ties(&mut rng, n),
                // Tenths: totals equal as real numbers differ in their last bits by the order
                // of their additions.
                _ => random_ties(&mut rng, n)
                    .into_iter()
                    .map(|row| row.into_iter().map(|v| v * 0.1).collect())
                    .collect(),
            };
            let d = matrix(&m);
            assert_eq!(
                build_init(n, k, &d),
                build_one_at_a_time(n, k, &d),
                "round {round}: n = {n}, k = {k}"
            );
        }
    }

    #[test]
    fn fasterpam_by_hand_after_build() {
        // From [2, 3] (cost 4, R = [24, 16]): x = 0 gives ΔTD = [0, 14], not a decrease; x = 1
        // gives [-1, 14]: medoids [1, 3], cost 3. x = 2 gives [1, 15], x = 4 gives [24, 0].
        // Pass 2: x = 0 gives [1, 17]; x = 1 was the last swap: stop.
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        let d = line(&p);
        let c = fasterpam(5, 2, &d, &build_init(5, 2, &d), 100);
        assert_eq!(c.medoids, vec![1, 3]);
        assert_eq!(c.assignment, vec![0, 0, 0, 1, 1]);
        assert_eq!(c.cost, 3.0);
        assert_eq!(c.iterations, 2);
    }

    #[test]
    fn one_medoid_walks_to_the_median() {
        // Totals to all items: 24, 21, 20, 28, 31. From item 4 (31): x = 0 (24), x = 1 (21) and
        // x = 2 (20) each swap; x = 3, x = 4 do not. Pass 2 tries 0 and 1 and stops at 2.
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        let c = fasterpam(5, 1, &line(&p), &[4], 100);
        assert_eq!(c.medoids, vec![2]);
        assert_eq!(c.assignment, vec![0; 5]);
        assert_eq!(c.cost, 20.0);
        assert_eq!(c.iterations, 2);
    }

    #[test]
    fn k_at_least_n_makes_singletons() {
        let p = [3.0, 1.0, 4.0];
        for k in [3, 4, 10] {
            let c = fasterpam(3, k, &line(&p), &[2, 1, 0], 100);
            assert_eq!(c.medoids, vec![0, 1, 2]);
            assert_eq!(c.assignment, vec![0, 1, 2]);
            assert_eq!(c.cost, 0.0);
            assert_eq!(c.iterations, 0);
        }
    }

    #[test]
    fn no_items_no_panic() {
        let p: [f64; 0] = [];
        let c = fasterpam(0, 3, &line(&p), &[], 100);
        assert!(c.medoids.is_empty() && c.assignment.is_empty());
        assert_eq!(c.cost, 0.0);
    }

    #[test]
    fn bad_init_is_repaired() {
        // [7, 1, 1] over 5 items with K = 2: 7 is out of range and the second 1 repeats, so the
        // start is [1, 0], the same medoids as `fasterpam_by_hand_from_first_items` in the other
        // order; the search still ends at the optimum, cost 3.
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        let c = fasterpam(5, 2, &line(&p), &[7, 1, 1], 100);
        assert_eq!(c.cost, 3.0);
        assert_consistent(5, &c, &line(&p));
        // K = 0 is read as K = 1.
        let c = fasterpam(5, 0, &line(&p), &[], 100);
        assert_eq!(c.medoids, vec![2]);
    }

    #[test]
    fn zero_passes_keeps_the_start() {
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        let c = fasterpam(5, 2, &line(&p), &[0, 1], 0);
        assert_eq!(c.medoids, vec![0, 1]);
        assert_eq!(c.assignment, vec![0, 1, 1, 1, 1]);
        assert_eq!(c.cost, 20.0);
        assert_eq!(c.iterations, 0);
        // One pass makes the swaps of pass 1 only.
        let c = fasterpam(5, 2, &line(&p), &[0, 1], 1);
        assert_eq!(c.medoids, vec![3, 1]);
        assert_eq!(c.iterations, 1);
    }

    #[test]
    fn zero_distances_never_empty_a_cluster() {
        let p = [5.0, 5.0, 5.0];
        let c = fasterpam(3, 2, &line(&p), &[0, 1], 100);
        assert_eq!(c.medoids, vec![0, 1]);
        assert_eq!(c.assignment, vec![0, 1, 0]);
        assert_eq!(c.cost, 0.0);
        assert_eq!(build_init(3, 2, &line(&p)), vec![0, 1]);
    }

    #[test]
    fn swap_deltas_match_brute_force() {
        // The O(k) decomposition against recomputing the cost of every swap, also after swaps.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for round in 0..100 {
            let n = rng.random_range(3..12);
            let k = rng.random_range(1..n);
            let m = if round % 2 == 0 {
                random_points(&mut rng, n)
            } else {
                random_ties(&mut rng, n)
            };
            let d = matrix(&m);
            let mut search = Search::new(n, (0..k).collect(), &d);
            for _ in 0..3 {
                let candidates: Vec<usize> = (0..n).filter(|&x| !search.is_medoid[x]).collect();
                for x in candidates {
                    let dist_x: Vec<f64> = (0..n).map(|o| d(o, x)).collect();
                    let (delta, i) = search.best_swap(&dist_x);
                    let before = cost_of(n, &search.medoids, &d);
                    let change = |j: usize| {
                        let mut medoids = search.medoids.clone();
                        medoids[j] = x;
                        cost_of(n, &medoids, &d) - before
                    };
                    let best = (0..k).map(change).fold(f64::INFINITY, f64::min);
                    assert!((delta - best).abs() < 1e-9, "{delta} vs {best}");
                    assert!((change(i) - best).abs() < 1e-9);
                    // No lower cluster gives the same best change.
                    assert!((0..i).all(|j| change(j) > best + 1e-9));
                    assert!((cost_of(n, &search.medoids, &d) - search.cost).abs() < 1e-9);
                }
                // Make some swap and check the caches keep up.
                let x = (0..n).find(|&x| !search.is_medoid[x]);
                if let Some(x) = x {
                    let dist_x: Vec<f64> = (0..n).map(|o| d(o, x)).collect();
                    search.swap(rng.random_range(0..k), x, &dist_x);
                    for o in 0..n {
                        let fresh = search.scan(o);
                        assert!((fresh.d_nearest - search.near[o].d_nearest).abs() < 1e-12);
                        assert_eq!(
                            d(o, search.medoids[search.near[o].nearest]),
                            search.near[o].d_nearest
                        );
                        if k > 1 {
                            assert!((fresh.d_second - search.near[o].d_second).abs() < 1e-12);
                            assert_ne!(search.near[o].nearest, search.near[o].second);
                            assert_eq!(
                                d(o, search.medoids[search.near[o].second]),
                                search.near[o].d_second
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn results_are_local_optima() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for round in 0..200 {
            let n = rng.random_range(2..16);
            let k = rng.random_range(1..=n.min(5));
            let m = if round % 2 == 0 {
                random_points(&mut rng, n)
            } else {
                random_ties(&mut rng, n)
            };
            let d = matrix(&m);
            let init: Vec<usize> = (0..k).collect();
            let c = fasterpam(n, k, &d, &init, 100);
            assert_consistent(n, &c, &d);
            assert_local_optimum(n, &c, &d);
            // From the paper's result FasterPAM can only improve it. (From the same first-K
            // start it usually ends lower too, but not always: the two searches stop at
            // different local optima; see `quick_comparison_with_paper`.)
            let paper = kmedoids::paper(n, k, &d);
            let polished = fasterpam(n, k, &d, &paper.medoids, 100);
            assert!(
                polished.cost <= paper.cost + 1e-12,
                "round {round}: {} > {}",
                polished.cost,
                paper.cost
            );
            assert_local_optimum(n, &polished, &d);
            let built = fasterpam(n, k, &d, &build_init(n, k, &d), 100);
            assert_consistent(n, &built, &d);
            assert_local_optimum(n, &built, &d);
        }
    }

    #[test]
    fn build_then_fasterpam_is_mostly_optimal() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut optimal = 0;
        let mut worst: f64 = 1.0;
        for round in 0..200 {
            let n = rng.random_range(2..=9);
            let k = rng.random_range(1..=n.min(3));
            let m = if round % 2 == 0 {
                random_points(&mut rng, n)
            } else {
                random_ties(&mut rng, n)
            };
            let d = matrix(&m);
            let c = fasterpam(n, k, &d, &build_init(n, k, &d), 100);
            let best = brute_force(n, k, &d);
            assert!(c.cost >= best - 1e-12);
            if c.cost <= best + 1e-12 {
                optimal += 1;
            }
            if best > 0.0 {
                worst = worst.max(c.cost / best);
            }
            assert!(
                c.cost <= 1.5 * best + 1e-12,
                "round {round}: {} vs {best}",
                c.cost
            );
        }
        eprintln!("BUILD + FasterPAM optimal on {optimal}/200, worst ratio {worst:.3}");
        // docs/quality.md quotes this count: the seeded instances give 195 today.
        assert!(optimal >= 195, "optimal on only {optimal}/200");
    }

    #[test]
    fn deterministic() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let m = random_ties(&mut rng, 30);
        let d = matrix(&m);
        let init = build_init(30, 4, &d);
        assert_eq!(init, build_init(30, 4, &d));
        let a = fasterpam(30, 4, &d, &[0, 1, 2, 3], 100);
        let b = fasterpam(30, 4, &d, &[0, 1, 2, 3], 100);
        assert_eq!(a, b);
        assert_eq!(
            fasterpam(30, 4, &d, &init, 100),
            fasterpam(30, 4, &d, &init, 100)
        );
    }

    #[test]
    fn quick_comparison_with_paper() {
        // Not a benchmark: cost only, on 200 random 2-D point sets, both from the first K items.
        // FasterPAM ends at a swap-local optimum and the paper's alternation at an
        // assignment-local one; neither dominates the other on every instance, so the first-K
        // comparison is checked as a rate, and the guarantee is checked from the paper's result.
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        let (n, k) = (40, 5);
        let first: Vec<usize> = (0..k).collect();
        let mut improvement = 0.0;
        let (mut better, mut worse) = (0, 0);
        for round in 0..200 {
            let m = random_points(&mut rng, n);
            let d = matrix(&m);
            let paper = kmedoids::paper(n, k, &d);
            let fast = fasterpam(n, k, &d, &first, 100);
            if fast.cost < paper.cost - 1e-12 {
                better += 1;
            } else if fast.cost > paper.cost + 1e-12 {
                worse += 1;
            }
            improvement += (paper.cost - fast.cost) / paper.cost;
            let polished = fasterpam(n, k, &d, &paper.medoids, 100);
            assert!(
                polished.cost <= paper.cost + 1e-12,
                "round {round}: {} > {}",
                polished.cost,
                paper.cost
            );
        }
        let mean = 100.0 * improvement / 200.0;
        eprintln!(
            "FasterPAM vs paper K-medoids from the first {k} items (n = {n}, 200 sets): mean cost \
             improvement {mean:.2}%, better on {better}, worse on {worse}"
        );
        assert!(mean > 0.0);
        assert!(worse <= 20, "worse on {worse}/200");
    }
}
