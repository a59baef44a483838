//! The split of the cells into `N` shards: greedy longest-processing-time first (Graham 1969,
//! "Bounds on multiprocessing timing anomalies"). Cells are taken by estimated cost, largest
//! first (equal costs by ascending index), each to the shard with the least load so far (equal
//! loads: the lowest shard index). It depends only on the costs and `N`, so every task of an
//! array computes the same split. Each shard's load is at most the mean plus the largest cell's
//! cost (the shard that ends largest was the least loaded when it took its last cell). A shard
//! runs its cells in index order.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The shards' cells and loads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    /// The cells of each shard, ascending.
    pub shards: Vec<Vec<u64>>,
    /// The estimated cost of each shard.
    pub loads: Vec<u64>,
}

impl Partition {
    /// The shard of each cell.
    pub fn shard_of(&self, cells: usize) -> Vec<usize> {
        let mut out = vec![usize::MAX; cells];
        for (s, list) in self.shards.iter().enumerate() {
            for &c in list {
                out[c as usize] = s;
            }
        }
        out
    }

    /// The largest load over the mean load, minus one (0.05 = the heaviest shard is 5 % above
    /// the mean).
    pub fn imbalance(&self) -> f64 {
        let n = self.loads.len().max(1) as f64;
        let total: f64 = self.loads.iter().map(|&l| l as f64).sum();
        let max = self.loads.iter().copied().max().unwrap_or(0) as f64;
        if total == 0.0 {
            0.0
        } else {
            max / (total / n) - 1.0
        }
    }
}

/// Splits cells `0..costs.len()` into `n` shards (see the module docs). `n` must be at least 1.
pub fn partition(costs: &[u64], n: u64) -> Partition {
    let n = n.max(1) as usize;
    let mut order: Vec<u64> = (0..costs.len() as u64).collect();
    order.sort_by_key(|&c| (Reverse(costs[c as usize]), c));
    let mut heap: BinaryHeap<Reverse<(u64, usize)>> = (0..n).map(|s| Reverse((0, s))).collect();
    let mut shards = vec![Vec::new(); n];
    let mut loads = vec![0u64; n];
    for c in order {
        let Some(Reverse((load, s))) = heap.pop() else {
            break;
        };
        shards[s].push(c);
        let new = load.saturating_add(costs[c as usize]);
        loads[s] = new;
        heap.push(Reverse((new, s)));
    }
    for s in &mut shards {
        s.sort_unstable();
    }
    Partition { shards, loads }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn every_cell_is_in_exactly_one_shard_and_shards_are_balanced(
            costs in proptest::collection::vec(1u64..1_000_000, 0..300),
            n in 1u64..=64,
        ) {
            let p = partition(&costs, n);
            prop_assert_eq!(p.shards.len() as u64, n);
            let mut seen = vec![0u32; costs.len()];
            for (s, list) in p.shards.iter().enumerate() {
                let mut load = 0u64;
                for w in list.windows(2) {
                    prop_assert!(w[0] < w[1], "shard {} not ascending", s);
                }
                for &c in list {
                    seen[c as usize] += 1;
                    load += costs[c as usize];
                }
                prop_assert_eq!(load, p.loads[s]);
            }
            prop_assert!(seen.iter().all(|&k| k == 1), "a cell not in exactly one shard");
            // Graham's bound: max load <= total / n + max cost.
            let total: u64 = costs.iter().sum();
            let max_cost = costs.iter().copied().max().unwrap_or(0);
            let max_load = p.loads.iter().copied().max().unwrap_or(0);
            prop_assert!(max_load as f64 <= total as f64 / n as f64 + max_cost as f64);
            // Deterministic.
            prop_assert_eq!(&partition(&costs, n), &p);
        }
    }

    #[test]
    fn equal_cells_spread_evenly() {
        let p = partition(&[5; 10], 4);
        assert_eq!(p.loads, vec![15, 15, 10, 10]);
        assert_eq!(p.shards[0], vec![0, 4, 8]);
        assert_eq!(partition(&[5; 3], 1).shards, vec![vec![0, 1, 2]]);
    }
}
