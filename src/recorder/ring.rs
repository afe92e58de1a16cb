//! A fixed-capacity ring of [`Record`]s: allocated once, overwritten oldest-first.

use super::record::Record;

/// The last `capacity` records. `push` never allocates; `copy_into` hands a snapshot to a
/// writer (in time order) so the file can be written without holding up the cycle.
#[derive(Debug, Clone)]
pub struct Ring {
    slots: Vec<Record>,
    /// Index of the next slot to write.
    next: usize,
    /// Records held (<= capacity).
    len: usize,
    /// Records pushed since creation.
    pushed: u64,
}

impl Ring {
    /// A ring holding the last `capacity` records (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Self {
            slots: vec![Record::default(); capacity],
            next: 0,
            len: 0,
            pushed: 0,
        }
    }

    /// Records the ring can hold.
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Records held now.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Records pushed since creation (including overwritten ones).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Appends one record, overwriting the oldest when full.
    pub fn push(&mut self, record: Record) {
        let cap = self.slots.len();
        if let Some(slot) = self.slots.get_mut(self.next) {
            *slot = record;
        }
        self.next = (self.next + 1) % cap;
        self.len = (self.len + 1).min(cap);
        self.pushed += 1;
    }

    /// The held records, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Record> {
        let cap = self.slots.len();
        let start = (self.next + cap - self.len) % cap;
        (0..self.len).filter_map(move |i| self.slots.get((start + i) % cap))
    }

    /// Replaces `out`'s contents with the held records, oldest first. `out` keeps its
    /// allocation, so a writer that reuses one buffer allocates once.
    pub fn copy_into(&self, out: &mut Vec<Record>) {
        out.clear();
        out.extend(self.iter().copied());
    }

    /// Appends to `out` the records pushed after the first `since` (as many as are still
    /// held), oldest first; returns the number pushed so far, the `since` of the next call.
    pub fn copy_newer(&self, since: u64, out: &mut Vec<Record>) -> u64 {
        let new = (self.pushed.saturating_sub(since)).min(self.len as u64) as usize;
        out.extend(self.iter().skip(self.len - new).copied());
        self.pushed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: f64) -> Record {
        Record {
            time: t,
            ..Record::default()
        }
    }

    #[test]
    fn keeps_the_newest_in_order_and_never_grows() {
        let mut r = Ring::new(3);
        assert!(r.is_empty());
        for t in 0..5 {
            r.push(at(t as f64));
        }
        let times: Vec<f64> = r.iter().map(|x| x.time).collect();
        assert_eq!(times, vec![2.0, 3.0, 4.0]);
        assert_eq!(r.len(), 3);
        assert_eq!(r.capacity(), 3);
        assert_eq!(r.pushed(), 5);
        let mut out = Vec::new();
        r.copy_into(&mut out);
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].time, 2.0);
        let mut newer = Vec::new();
        assert_eq!(r.copy_newer(3, &mut newer), 5);
        assert_eq!(
            newer.iter().map(|x| x.time).collect::<Vec<_>>(),
            vec![3.0, 4.0]
        );
        newer.clear();
        // More pushed than held since: only what is still held.
        r.copy_newer(0, &mut newer);
        assert_eq!(newer.len(), 3);
    }

    #[test]
    fn a_partial_ring_iterates_what_it_holds() {
        let mut r = Ring::new(10);
        for t in 0..4 {
            r.push(at(t as f64 * 0.5));
        }
        let times: Vec<f64> = r.iter().map(|x| x.time).collect();
        assert_eq!(times, vec![0.0, 0.5, 1.0, 1.5]);
    }

    #[test]
    fn zero_capacity_is_one() {
        let mut r = Ring::new(0);
        r.push(at(1.0));
        r.push(at(2.0));
        assert_eq!(r.iter().map(|x| x.time).collect::<Vec<_>>(), vec![2.0]);
    }
}
