//! K-medoids over segments (section 4.2, Eq. 2).
//!
//! The paper's variant: the first K segments are the initial medoids; then every segment joins its
//! closest medoid (ties to the lower cluster index) and every cluster takes as its medoid the member
//! with the least total distance to the other members (ties to the lower segment index), until no
//! assignment changes. A medoid always belongs to its own cluster, so no cluster is ever empty even
//! when two segments are at distance zero.

use serde::{Deserialize, Serialize};

/// Which K-medoids algorithm clusters the segments inside the fitness.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum KMedoidsMethod {
    /// Section 4.2 exactly: first K segments as seeds, alternate until assignments settle.
    #[default]
    Paper,
    /// PAM's BUILD seeds, then FasterPAM's eager swaps (Schubert and Rousseeuw 2021), which reach
    /// a lower Eq. 2 cost; see [`super::fasterpam`].
    #[value(help = "PAM BUILD seeds, then FasterPAM swaps")]
    FasterPam,
}

/// A clustering of `n` items into `k` clusters.
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    /// The medoid item of each cluster.
    pub medoids: Vec<usize>,
    /// The cluster of each item.
    pub assignment: Vec<usize>,
    /// Eq. 2: the sum over items of the distance to their medoid.
    pub cost: f64,
    /// How many assignment passes ran.
    pub iterations: usize,
}

/// A safety net: the alternation normally settles in a handful of passes.
const MAX_ITERATIONS: usize = 1000;

/// Clusters `n` items into `k` (with `1 <= k <= n`) by `method`, with `d(i, j)` the distance
/// between items `i` and `j`.
pub fn cluster(
    method: KMedoidsMethod,
    n: usize,
    k: usize,
    d: &impl Fn(usize, usize) -> f64,
) -> Clustering {
    match method {
        KMedoidsMethod::Paper => paper(n, k, d),
        KMedoidsMethod::FasterPam => {
            let init = super::fasterpam::build_init(n, k, d);
            super::fasterpam::fasterpam(n, k, d, &init, 100)
        }
    }
}

/// The paper's alternating K-medoids; see the module docs.
pub fn paper(n: usize, k: usize, d: &impl Fn(usize, usize) -> f64) -> Clustering {
    let k = k.clamp(1, n.max(1));
    let mut medoids: Vec<usize> = (0..k).collect();
    let mut assignment: Vec<usize> = Vec::new();
    let mut iterations = 0;
    loop {
        iterations += 1;
        let next = assign(n, &medoids, d);
        if next == assignment || iterations > MAX_ITERATIONS {
            assignment = next;
            break;
        }
        assignment = next;
        for (c, medoid) in medoids.iter_mut().enumerate() {
            let members: Vec<usize> = (0..n).filter(|&i| assignment[i] == c).collect();
            let mut best = (f64::INFINITY, *medoid);
            for &m in &members {
                let total: f64 = members.iter().map(|&i| d(i, m)).sum();
                if total < best.0 {
                    best = (total, m);
                }
            }
            *medoid = best.1;
        }
    }
    // The loop ends on an assignment made from the final medoids, so it is kept, not redone.
    with_cost(medoids, assignment, d, iterations)
}

/// The clustering of `n` items by `medoids`: each item's nearest medoid (ties to the lower
/// cluster, medoids in their own) and the Eq. 2 cost.
pub(crate) fn clustering_for(
    medoids: Vec<usize>,
    n: usize,
    d: &impl Fn(usize, usize) -> f64,
    iterations: usize,
) -> Clustering {
    let assignment = assign(n, &medoids, d);
    with_cost(medoids, assignment, d, iterations)
}

/// A clustering from medoids and the assignment they make, with its Eq. 2 cost.
fn with_cost(
    medoids: Vec<usize>,
    assignment: Vec<usize>,
    d: &impl Fn(usize, usize) -> f64,
    iterations: usize,
) -> Clustering {
    let cost = (0..assignment.len())
        .map(|i| d(i, medoids[assignment[i]]))
        .sum();
    Clustering {
        medoids,
        assignment,
        cost,
        iterations,
    }
}

/// Each item's closest medoid, ties to the lower cluster; medoids keep their own cluster.
fn assign(n: usize, medoids: &[usize], d: &impl Fn(usize, usize) -> f64) -> Vec<usize> {
    (0..n)
        .map(|i| {
            if let Some(own) = medoids.iter().position(|&m| m == i) {
                return own;
            }
            let mut best = (f64::INFINITY, 0);
            for (c, &m) in medoids.iter().enumerate() {
                let dist = d(i, m);
                if dist < best.0 {
                    best = (dist, c);
                }
            }
            best.1
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(points: &[f64]) -> impl Fn(usize, usize) -> f64 + '_ {
        move |i, j| (points[i] - points[j]).abs()
    }

    #[test]
    fn paper_kmedoids_by_hand() {
        // Points 0, 1, 2, 10, 11 with K = 2: seeds are items 0 and 1.
        // Pass 1: 0 -> c0, 1 -> c1, 2 -> c1 (1 < 2), 3 and 4 -> c1.
        //   Update: c0 = {0} keeps 0; c1 = {1, 2, 3, 4} has totals 20, 18, 18, 20: item 2 (the
        //   lower of the tie).
        // Pass 2: item 1 is 1 from both medoids: the tie goes to c0. 3, 4 -> c1.
        //   Update: c0 = {0, 1}: totals 1, 1 -> 0; c1 = {2, 3, 4}: totals 17, 9, 10 -> 3.
        // Pass 3: 2 -> c0 (2 < 8). Update: c0 = {0, 1, 2}: totals 3, 2, 3 -> 1; c1 = {3, 4} -> 3.
        // Pass 4: nothing changes.
        let p = [0.0, 1.0, 2.0, 10.0, 11.0];
        let c = paper(5, 2, &line(&p));
        assert_eq!(c.medoids, vec![1, 3]);
        assert_eq!(c.assignment, vec![0, 0, 0, 1, 1]);
        assert_eq!(c.cost, 1.0 + 0.0 + 1.0 + 0.0 + 1.0);
        assert_eq!(c.iterations, 4);
    }

    #[test]
    fn k_equal_n_makes_singletons() {
        let p = [3.0, 1.0, 4.0, 1.5];
        let c = paper(4, 4, &line(&p));
        assert_eq!(c.medoids, vec![0, 1, 2, 3]);
        assert_eq!(c.assignment, vec![0, 1, 2, 3]);
        assert_eq!(c.cost, 0.0);
    }

    #[test]
    fn zero_distances_never_empty_a_cluster() {
        let p = [5.0, 5.0, 5.0];
        let c = paper(3, 2, &line(&p));
        for k in 0..2 {
            assert!(c.assignment.contains(&k));
        }
    }
}
