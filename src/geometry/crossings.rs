//! The boundaries a ray crosses before it stops, found in the traversal that finds where
//! it stops.
//!
//! A segment through media crosses invisible `null` boundaries, which are never path
//! vertices. Instead of one closest-hit traversal per boundary (each restarting at the
//! root from the boundary just crossed), [`super::bvh::Bvh::intersect_crossing`] finds the
//! closest hit on a surface that stops the ray and, in the same traversal, every hit on a
//! boundary nearer than it. [`Crossings`] holds the nearest [`CROSSINGS_BATCH`] of those;
//! a ray crossing more (rare: a stack of boundaries) is queried again, the same ray, for
//! the boundaries after the last one kept ([`Crossings::next_batch`]), so that every
//! run of the segment is measured along one ray.

use super::Hit;

/// Boundary hits kept per query.
pub const CROSSINGS_BATCH: usize = 16;

/// The boundary hits of one query: the nearest [`CROSSINGS_BATCH`] with `t` below the
/// stopping hit's, sorted by distance once [`Crossings::finish`] ran.
#[derive(Clone, Debug)]
pub struct Crossings {
    hits: [Hit; CROSSINGS_BATCH],
    len: usize,
    /// The nearest boundary hit left out for want of room (infinite: none).
    dropped: f32,
    /// Hits up to this one, in (distance, primitive) order, were handed out by an earlier
    /// batch and are not offered again.
    after: Option<(f32, u32)>,
}

/// The order of hits: by distance, then by primitive (so that it does not depend on the
/// traversal's order).
#[inline]
fn before(a: &Hit, b: &Hit) -> bool {
    (a.t, a.prim) < (b.t, b.prim)
}

impl Default for Crossings {
    fn default() -> Crossings {
        Crossings {
            hits: [Hit { t: 0.0, prim: 0 }; CROSSINGS_BATCH],
            len: 0,
            dropped: f32::INFINITY,
            after: None,
        }
    }
}

impl Crossings {
    /// Empties the list for a new ray.
    #[inline]
    pub fn clear(&mut self) {
        self.len = 0;
        self.dropped = f32::INFINITY;
        self.after = None;
    }

    /// Empties the list for the next query along the same ray, which offers only the
    /// hits after the last one this batch held.
    #[inline]
    pub fn next_batch(&mut self) {
        if let Some(last) = self.hits().last() {
            self.after = Some((last.t, last.prim));
        }
        self.len = 0;
        self.dropped = f32::INFINITY;
    }

    /// A boundary hit found by the traversal (in any order): kept if it is among the
    /// nearest [`CROSSINGS_BATCH`] offered.
    #[inline]
    pub fn offer(&mut self, hit: Hit) {
        if let Some((t, prim)) = self.after {
            if (hit.t, hit.prim) <= (t, prim) {
                return;
            }
        }
        if self.len < CROSSINGS_BATCH {
            self.hits[self.len] = hit;
            self.len += 1;
            return;
        }
        let mut far = 0;
        for i in 1..CROSSINGS_BATCH {
            if before(&self.hits[far], &self.hits[i]) {
                far = i;
            }
        }
        let worst = self.hits[far];
        if before(&hit, &worst) {
            self.dropped = self.dropped.min(worst.t);
            self.hits[far] = hit;
        } else {
            self.dropped = self.dropped.min(hit.t);
        }
    }

    /// Keeps the hits nearer than `stop` (the distance of the hit that stops the ray,
    /// infinite for none), sorted near to far (ties by primitive, so the order does not
    /// depend on the traversal's).
    #[inline]
    pub fn finish(&mut self, stop: f32) {
        let mut n = 0;
        for i in 0..self.len {
            if self.hits[i].t < stop {
                self.hits[n] = self.hits[i];
                n += 1;
            }
        }
        self.len = n;
        self.hits[..n].sort_unstable_by(|a, b| a.t.total_cmp(&b.t).then(a.prim.cmp(&b.prim)));
    }

    /// Whether the list holds every boundary before the stopping hit at `stop`. When it
    /// does not, the ray's fate beyond the last hit kept is unknown: query the same ray
    /// again after [`Crossings::next_batch`].
    #[inline]
    pub fn complete(&self, stop: f32) -> bool {
        !(self.dropped < stop)
    }

    /// The hits kept, near to far.
    #[inline]
    pub fn hits(&self) -> &[Hit] {
        &self.hits[..self.len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_nearest_and_says_when_some_were_left_out() {
        let mut c = Crossings::default();
        let n = CROSSINGS_BATCH as u32 + 5;
        // Offered far to near, then shuffled by a stride.
        for k in 0..n {
            let i = (k * 5) % n;
            c.offer(Hit {
                t: 1.0 + i as f32,
                prim: i,
            });
        }
        c.finish(f32::INFINITY);
        let ts: Vec<f32> = c.hits().iter().map(|h| h.t).collect();
        let want: Vec<f32> = (0..CROSSINGS_BATCH).map(|i| 1.0 + i as f32).collect();
        assert_eq!(ts, want);
        assert!(!c.complete(f32::INFINITY));
        // Everything left out lies beyond a stop at the last kept hit's distance.
        assert!(c.complete(CROSSINGS_BATCH as f32 + 1.0));
        // The next batch offers only what comes after.
        c.next_batch();
        for i in 0..n {
            c.offer(Hit {
                t: 1.0 + i as f32,
                prim: i,
            });
        }
        c.finish(f32::INFINITY);
        let ts: Vec<u32> = c.hits().iter().map(|h| h.prim).collect();
        assert_eq!(ts, (CROSSINGS_BATCH as u32..n).collect::<Vec<_>>());
        assert!(c.complete(f32::INFINITY));
    }

    #[test]
    fn a_tie_split_between_batches_is_handed_out_once() {
        let mut c = Crossings::default();
        let hit = |prim| Hit { t: 2.0, prim };
        for prim in 0..CROSSINGS_BATCH as u32 + 2 {
            c.offer(hit(prim));
        }
        c.finish(f32::INFINITY);
        assert_eq!(
            c.hits().last().map(|h| h.prim),
            Some(CROSSINGS_BATCH as u32 - 1)
        );
        assert!(!c.complete(f32::INFINITY));
        c.next_batch();
        for prim in (0..CROSSINGS_BATCH as u32 + 2).rev() {
            c.offer(hit(prim));
        }
        c.finish(f32::INFINITY);
        let rest: Vec<u32> = c.hits().iter().map(|h| h.prim).collect();
        assert_eq!(
            rest,
            vec![CROSSINGS_BATCH as u32, CROSSINGS_BATCH as u32 + 1]
        );
    }

    #[test]
    fn drops_hits_beyond_the_stop_and_sorts_ties_by_primitive() {
        let mut c = Crossings::default();
        for (t, prim) in [(3.0, 1), (1.0, 9), (1.0, 2), (5.0, 4)] {
            c.offer(Hit { t, prim });
        }
        c.finish(4.0);
        let got: Vec<(f32, u32)> = c.hits().iter().map(|h| (h.t, h.prim)).collect();
        assert_eq!(got, vec![(1.0, 2), (1.0, 9), (3.0, 1)]);
        assert!(c.complete(4.0));
        c.clear();
        assert!(c.hits().is_empty());
    }
}
