//! An in-memory index of points with payloads: exact radius and k-nearest queries.
//!
//! The points live in an R*-tree (`rstar`), so a k-nearest query walks outward from the
//! query point and stops as soon as no unvisited point can be nearer than the k-th found,
//! however many points lie inside the search radius. Items are never removed: the
//! service's correction vectors are append-only.

use std::collections::HashSet;

use nalgebra::Vector3;
use rstar::RTree;
use rstar::primitives::GeomWithData;

/// A point set with payloads.
#[derive(Debug, Clone)]
pub struct SpatialIndex<T> {
    tree: RTree<GeomWithData<[f64; 3], usize>>,
    items: Vec<T>,
    points: Vec<[f64; 3]>,
    ids: HashSet<i64>,
}

impl<T> Default for SpatialIndex<T> {
    fn default() -> Self {
        SpatialIndex {
            tree: RTree::new(),
            items: Vec::new(),
            points: Vec::new(),
            ids: HashSet::new(),
        }
    }
}

impl<T> SpatialIndex<T> {
    /// An empty index.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add an item under a unique `id`; an id already present is ignored (returns false).
    /// Non-finite points are refused.
    pub fn insert(&mut self, id: i64, point: Vector3<f64>, payload: T) -> bool {
        match self.admit(id, point, payload) {
            Some(leaf) => {
                self.tree.insert(leaf);
                true
            }
            None => false,
        }
    }

    /// Record an item whose point is finite and whose id is new, and return its leaf for
    /// the tree (which the caller adds); `None` for one refused.
    fn admit(
        &mut self,
        id: i64,
        point: Vector3<f64>,
        payload: T,
    ) -> Option<GeomWithData<[f64; 3], usize>> {
        if !point.iter().all(|x| x.is_finite()) || !self.ids.insert(id) {
            return None;
        }
        let leaf = GeomWithData::new([point.x, point.y, point.z], self.items.len());
        self.items.push(payload);
        self.points.push([point.x, point.y, point.z]);
        Some(leaf)
    }

    /// Add many items, as [`SpatialIndex::insert`] does one at a time (duplicate ids and
    /// non-finite points are passed over); the number added. Into an empty index the tree
    /// is bulk-loaded, which packs its nodes tighter than a sequence of inserts, so that a
    /// query visits fewer of them.
    pub fn extend(&mut self, items: impl IntoIterator<Item = (i64, Vector3<f64>, T)>) -> usize {
        if !self.items.is_empty() {
            let mut added = 0;
            for (id, p, t) in items {
                added += usize::from(self.insert(id, p, t));
            }
            return added;
        }
        let leaves: Vec<_> = items
            .into_iter()
            .filter_map(|(id, p, t)| self.admit(id, p, t))
            .collect();
        let added = leaves.len();
        self.tree = RTree::bulk_load(leaves);
        added
    }

    /// Every item, in insertion order.
    pub fn iter(&self) -> impl Iterator<Item = &T> {
        self.items.iter()
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    fn valid_query(point: &Vector3<f64>, radius_m: f64) -> bool {
        radius_m.is_finite() && radius_m >= 0.0 && point.iter().all(|x| x.is_finite())
    }

    /// Every item within `radius_m` of `point` (inclusive) that passes `keep`, with its
    /// distance, in no particular order.
    pub fn within<'a>(
        &'a self,
        point: &Vector3<f64>,
        radius_m: f64,
        keep: impl Fn(&T) -> bool,
    ) -> Vec<(&'a T, f64)> {
        if !Self::valid_query(point, radius_m) {
            return Vec::new();
        }
        self.tree
            .locate_within_distance([point.x, point.y, point.z], radius_m * radius_m)
            .filter_map(|g| {
                let t = &self.items[g.data];
                keep(t).then(|| (t, distance_m(g.geom(), point)))
            })
            .collect()
    }

    /// The at most `limit` items within `radius_m` of `point` that pass `keep` with the
    /// smallest `key`, in increasing key: a page of a radius query, with the page size
    /// pushed into the walk (a heap of `limit` items, never the whole match set).
    pub fn within_first<'a>(
        &'a self,
        point: &Vector3<f64>,
        radius_m: f64,
        limit: usize,
        key: impl Fn(&T) -> i64,
        keep: impl Fn(&T) -> bool,
    ) -> Vec<(&'a T, f64)> {
        if !Self::valid_query(point, radius_m) || limit == 0 {
            return Vec::new();
        }
        let mut heap: std::collections::BinaryHeap<(i64, usize)> =
            std::collections::BinaryHeap::with_capacity(limit + 1);
        for g in self
            .tree
            .locate_within_distance([point.x, point.y, point.z], radius_m * radius_m)
        {
            let t = &self.items[g.data];
            if !keep(t) {
                continue;
            }
            let k = key(t);
            if heap.len() < limit {
                heap.push((k, g.data));
            } else if heap.peek().is_some_and(|top| k < top.0) {
                heap.pop();
                heap.push((k, g.data));
            }
        }
        let mut out: Vec<(i64, usize)> = heap.into_vec();
        out.sort_unstable();
        out.into_iter()
            .map(|(_, i)| (&self.items[i], distance_m(&self.points[i], point)))
            .collect()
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
        if k == 0 || !Self::valid_query(point, radius_m) {
            return Vec::new();
        }
        let r2 = radius_m * radius_m;
        // (item, squared distance), in the tree's nondecreasing distance order. Past the
        // k-th, only items at exactly its distance can still displace it (through `tie`).
        let mut found: Vec<(&T, f64)> = Vec::new();
        for (g, d2) in self
            .tree
            .nearest_neighbor_iter_with_distance_2([point.x, point.y, point.z])
        {
            if d2 > r2 || (found.len() >= k && d2 > found[k - 1].1) {
                break;
            }
            let t = &self.items[g.data];
            if keep(t) {
                found.push((t, d2));
            }
        }
        found.sort_by(|a, b| a.1.total_cmp(&b.1).then_with(|| tie(a.0, b.0)));
        found.truncate(k);
        found.into_iter().map(|(t, d2)| (t, d2.sqrt())).collect()
    }
}

fn distance_m(p: &[f64; 3], q: &Vector3<f64>) -> f64 {
    (Vector3::from(*p) - q).norm()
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
        let mut inserted = SpatialIndex::new();
        let mut all = Vec::new();
        for id in 0..3000 {
            let p = Vector3::new(next(), next(), next()) * 0.6;
            assert!(inserted.insert(id, p, id));
            all.push((id, p));
        }
        assert!(
            !inserted.insert(7, Vector3::zeros(), 7),
            "duplicate ids are ignored"
        );
        assert_eq!(inserted.len(), 3000);
        // The same points bulk-loaded (with a duplicate id and a NaN point passed over),
        // then 500 more inserted on top: both indexes answer as brute force does.
        let mut bulk = SpatialIndex::new();
        let offered = all.iter().map(|&(id, p)| (id, p, id)).chain([
            (7, Vector3::zeros(), 7),
            (9999, Vector3::new(f64::NAN, 0.0, 0.0), 9999),
        ]);
        assert_eq!(bulk.extend(offered), 3000);
        for id in 3000..3500 {
            let p = Vector3::new(next(), next(), next()) * 0.6;
            all.push((id, p));
        }
        assert_eq!(
            bulk.extend(all[3000..].iter().map(|&(id, p)| (id, p, id))),
            500
        );
        assert_eq!(
            inserted.extend(all[3000..].iter().map(|&(id, p)| (id, p, id))),
            500
        );
        assert_eq!(bulk.len(), 3500);
        for index in [&inserted, &bulk] {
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

    #[test]
    fn a_paged_radius_query_is_the_first_ids_of_the_brute_force_match() {
        // Points on a 10 × 10 × 10 lattice of 1 cm, ids in a scrambled order: the first
        // `limit` ids within the radius (and passing the filter) are those of a sort of
        // every point by id, cut.
        let mut idx = SpatialIndex::new();
        let mut all = Vec::new();
        for n in 0..1000_i64 {
            let id = (n * 7919) % 1000;
            let p = Vector3::new((n % 10) as f64, ((n / 10) % 10) as f64, (n / 100) as f64) * 0.01;
            idx.insert(id, p, (id, p));
            all.push((id, p));
        }
        let centre = Vector3::new(0.045, 0.045, 0.045);
        for (radius, limit) in [(0.02, 5), (0.03, 50), (1.0, 1001), (0.0001, 3)] {
            let got: Vec<i64> = idx
                .within_first(&centre, radius, limit, |t| t.0, |t| t.0 % 3 != 0)
                .into_iter()
                .map(|(t, d)| {
                    assert!((d - (t.1 - centre).norm()).abs() < 1e-15);
                    t.0
                })
                .collect();
            let mut want: Vec<i64> = all
                .iter()
                .filter(|(id, p)| (p - centre).norm() <= radius && id % 3 != 0)
                .map(|(id, _)| *id)
                .collect();
            want.sort_unstable();
            want.truncate(limit);
            assert_eq!(got, want, "radius {radius}, limit {limit}");
        }
    }

    #[test]
    fn equal_distances_are_ordered_by_tie_and_filtered_items_skipped() {
        // Six points 1 cm from the origin along the axes, ids 0..6, and a nearer point
        // (id 6) that the filter refuses.
        let mut index = SpatialIndex::new();
        let axes = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
        ];
        for (id, a) in axes.iter().enumerate() {
            assert!(index.insert(id as i64, a * 0.01, id as i64));
        }
        assert!(index.insert(6, Vector3::new(0.001, 0.0, 0.0), 6));
        assert!(!index.insert(8, Vector3::new(f64::NAN, 0.0, 0.0), 8));
        let got: Vec<(i64, f64)> = index
            .nearest(&Vector3::zeros(), 0.05, 3, |id| *id != 6, |a, b| b.cmp(a))
            .iter()
            .map(|(id, d)| (**id, *d))
            .collect();
        // Largest ids first among the equal distances.
        assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), vec![5, 4, 3]);
        assert!(got.iter().all(|g| (g.1 - 0.01).abs() < 1e-15));
        // The radius is inclusive, and nothing comes back beyond it or for k = 0.
        assert_eq!(
            index
                .nearest(&Vector3::zeros(), 0.01, 9, |_| true, |a, b| a.cmp(b))
                .len(),
            7
        );
        assert!(
            index
                .nearest(&Vector3::zeros(), 0.0099, 9, |id| *id != 6, |a, b| a.cmp(b))
                .is_empty()
        );
        assert!(
            index
                .nearest(&Vector3::zeros(), 0.05, 0, |_| true, |a, b| a.cmp(b))
                .is_empty()
        );
        assert!(
            index
                .within(&Vector3::zeros(), f64::NAN, |_| true)
                .is_empty()
        );
    }
}
