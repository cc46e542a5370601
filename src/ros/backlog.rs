//! A bounded first-in first-out queue that drops its oldest items when full:
//! the node's `robot_states` transitions wait in one for the DDS writer.
//!
//! `coalition/robot_states` is reliable, volatile, keep last 1000: DDS itself
//! lets a slow reader miss old samples. RustDDS's reliable writer, though,
//! blocks once its send window (8192 unacknowledged samples) is full, so with
//! a slow subscriber the transitions the event loop makes (about 12,000 per
//! request at 10,000 robots) would pile up in front of it without bound.
//! This queue bounds that pile: when it is full, the oldest pending
//! transition gives way to the new one (as keep last does), and the drops are
//! counted. Answers and fleet status do not go through it.
use std::collections::VecDeque;

/// A FIFO of at most `capacity` items; pushing onto a full one drops the
/// oldest item.
#[derive(Debug)]
pub struct DropOldest<T> {
    items: VecDeque<T>,
    capacity: usize,
    dropped: u64,
}

impl<T> DropOldest<T> {
    /// An empty queue for at most `capacity` items (at least one).
    pub fn new(capacity: usize) -> DropOldest<T> {
        DropOldest {
            items: VecDeque::new(),
            capacity: capacity.max(1),
            dropped: 0,
        }
    }

    /// The most items it holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// No item waiting.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Items dropped since the queue was made.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Appends `item`; when the queue is full, the oldest item is dropped
    /// first (and counted).
    pub fn push(&mut self, item: T) {
        if self.items.len() >= self.capacity {
            self.items.pop_front();
            self.dropped += 1;
        }
        self.items.push_back(item);
    }

    /// Appends every item of `items` in order (see [`DropOldest::push`]).
    pub fn extend(&mut self, items: impl IntoIterator<Item = T>) {
        for item in items {
            self.push(item);
        }
    }

    /// Takes up to `max` of the oldest items, oldest first.
    pub fn take(&mut self, max: usize) -> Vec<T> {
        let n = max.min(self.items.len());
        self.items.drain(..n).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_below_capacity_drops_nothing() {
        let mut q = DropOldest::new(4);
        q.extend([1, 2, 3]);
        assert_eq!((q.len(), q.dropped()), (3, 0));
        assert_eq!(q.take(2), vec![1, 2]);
        q.push(4);
        q.push(5);
        assert_eq!(q.take(10), vec![3, 4, 5]);
        assert!(q.is_empty());
        assert_eq!(q.take(10), Vec::<i32>::new());
        assert_eq!(q.dropped(), 0);
    }

    #[test]
    fn full_queue_drops_the_oldest_and_counts() {
        let mut q = DropOldest::new(3);
        q.extend(1..=3);
        q.push(4);
        assert_eq!(q.dropped(), 1);
        assert_eq!(q.len(), 3);
        q.extend(5..=9);
        // 1..=6 dropped, the newest three kept in order.
        assert_eq!(q.dropped(), 6);
        assert_eq!(q.take(1), vec![7]);
        // Room for one again: no drop.
        q.push(10);
        assert_eq!(q.dropped(), 6);
        assert_eq!(q.take(usize::MAX), vec![8, 9, 10]);
        // The counter is cumulative.
        q.extend(11..=15);
        assert_eq!(q.dropped(), 8);
        assert_eq!(q.take(usize::MAX), vec![13, 14, 15]);
    }

    #[test]
    fn capacity_is_at_least_one() {
        let mut q = DropOldest::new(0);
        assert_eq!(q.capacity(), 1);
        q.extend(["a", "b"]);
        assert_eq!((q.take(5), q.dropped()), (vec!["b"], 1));
    }
}
