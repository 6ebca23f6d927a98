//! An in-memory spatial hash of points with payloads: exact radius and k-nearest queries.
//!
//! Points go in cubic cells of a fixed edge; a query visits the cells that overlap the
//! query sphere's bounding box and tests exact distances, so answers are exact whatever
//! the cell size (which only trades cells visited against points tested). Items are never
//! removed: the service's correction vectors are append-only.

use std::collections::{HashMap, HashSet};

use nalgebra::Vector3;

/// A point set with payloads.
#[derive(Debug, Clone)]
pub struct SpatialIndex<T> {
    cell_m: f64,
    cells: HashMap<[i64; 3], Vec<usize>>,
    items: Vec<(Vector3<f64>, T)>,
    ids: HashSet<i64>,
}

impl<T> SpatialIndex<T> {
    /// An empty index with cells of edge `cell_m` (positive and finite, else 0.05 m).
    pub fn new(cell_m: f64) -> Self {
        SpatialIndex {
            cell_m: if cell_m.is_finite() && cell_m > 0.0 {
                cell_m
            } else {
                0.05
            },
            cells: HashMap::new(),
            items: Vec::new(),
            ids: HashSet::new(),
        }
    }

    fn cell(&self, p: &Vector3<f64>) -> [i64; 3] {
        [0, 1, 2].map(|k| (p[k] / self.cell_m).floor() as i64)
    }

    /// Add an item under a unique `id`; an id already present is ignored (returns false).
    /// Non-finite points are refused.
    pub fn insert(&mut self, id: i64, point: Vector3<f64>, payload: T) -> bool {
        if !point.iter().all(|x| x.is_finite()) || !self.ids.insert(id) {
            return false;
        }
        let c = self.cell(&point);
        self.cells.entry(c).or_default().push(self.items.len());
        self.items.push((point, payload));
        true
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Every item within `radius_m` of `point` (inclusive) that passes `keep`, with its
    /// distance, in no particular order.
    pub fn within<'a>(
        &'a self,
        point: &Vector3<f64>,
        radius_m: f64,
        keep: impl Fn(&T) -> bool,
    ) -> Vec<(&'a T, f64)> {
        let mut out = Vec::new();
        if !(radius_m.is_finite() && radius_m >= 0.0 && point.iter().all(|x| x.is_finite())) {
            return out;
        }
        let lo = self.cell(&point.add_scalar(-radius_m));
        let hi = self.cell(&point.add_scalar(radius_m));
        let r2 = radius_m * radius_m;
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    let Some(members) = self.cells.get(&[x, y, z]) else {
                        continue;
                    };
                    for &i in members {
                        let (p, t) = &self.items[i];
                        let d2 = (p - point).norm_squared();
                        if d2 <= r2 && keep(t) {
                            out.push((t, d2.sqrt()));
                        }
                    }
                }
            }
        }
        out
    }

    /// The `k` items nearest `point` within `radius_m` that pass `keep`, nearest first;
    /// `tie` orders equal distances (smaller first).
    pub fn nearest<'a>(
        &'a self,
        point: &Vector3<f64>,
        radius_m: f64,
        k: usize,
        keep: impl Fn(&T) -> bool,
        tie: impl Fn(&T, &T) -> std::cmp::Ordering,
    ) -> Vec<(&'a T, f64)> {
        let mut found = self.within(point, radius_m, keep);
        found.sort_by(|a, b| a.1.total_cmp(&b.1).then_with(|| tie(a.0, b.0)));
        found.truncate(k);
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queries_match_brute_force_across_cell_boundaries() {
        let mut state = 5u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut index = SpatialIndex::new(0.05);
        let mut all = Vec::new();
        for id in 0..3000 {
            let p = Vector3::new(next(), next(), next()) * 0.6;
            assert!(index.insert(id, p, id));
            all.push((id, p));
        }
        assert!(
            !index.insert(7, Vector3::zeros(), 7),
            "duplicate ids are ignored"
        );
        assert_eq!(index.len(), 3000);
        for _ in 0..200 {
            let q = Vector3::new(next(), next(), next()) * 0.6;
            for r in [0.0, 0.01, 0.049, 0.05, 0.13] {
                let mut got: Vec<i64> = index
                    .within(&q, r, |id| id % 3 != 0)
                    .iter()
                    .map(|(id, _)| **id)
                    .collect();
                got.sort_unstable();
                let want: Vec<i64> = all
                    .iter()
                    .filter(|(id, p)| (p - q).norm() <= r && id % 3 != 0)
                    .map(|(id, _)| *id)
                    .collect();
                assert_eq!(got, want, "r = {r}");
            }
            let near: Vec<i64> = index
                .nearest(&q, 0.2, 4, |_| true, |a, b| b.cmp(a))
                .iter()
                .map(|(id, _)| **id)
                .collect();
            let mut brute: Vec<(f64, i64)> = all
                .iter()
                .map(|(id, p)| ((p - q).norm(), *id))
                .filter(|(d, _)| *d <= 0.2)
                .collect();
            brute.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
            let want: Vec<i64> = brute.iter().take(4).map(|(_, id)| *id).collect();
            assert_eq!(near, want);
        }
    }
}
