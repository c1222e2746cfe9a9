//! The packets that arrived in one tick, as a bounded `Copy` list, so a
//! core's inputs stay a plain value (recordable, replayable) and no tick
//! allocates.

/// At most `N` packets of type `P`; a packet beyond `N` is counted in
/// [`overflow`](Self::overflow), never silently dropped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received<P: Copy + Default, const N: usize> {
    len: usize,
    items: [P; N],
    overflow: u32,
}

impl<P: Copy + Default, const N: usize> Default for Received<P, N> {
    fn default() -> Self {
        Self {
            len: 0,
            items: [P::default(); N],
            overflow: 0,
        }
    }
}

impl<P: Copy + Default, const N: usize> Received<P, N> {
    /// Empty.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add `p`; false (and counted) if the list is full.
    pub fn push(&mut self, p: P) -> bool {
        if self.len == N {
            self.overflow = self.overflow.saturating_add(1);
            return false;
        }
        self.items[self.len] = p;
        self.len += 1;
        true
    }

    /// The packets, in arrival order.
    pub fn as_slice(&self) -> &[P] {
        &self.items[..self.len]
    }

    /// How many arrived and were kept.
    pub fn len(&self) -> usize {
        self.len
    }

    /// None arrived.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// How many arrived beyond the capacity `N` (the loop counts them as
    /// refused: a tick that sees more than `N` packets is starved of time).
    pub fn overflow(&self) -> u32 {
        self.overflow
    }

    /// Set the overflow count (a recorded list read back).
    pub fn set_overflow(&mut self, n: u32) {
        self.overflow = n;
    }

    /// Empty again (the overflow count too).
    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = 0;
    }
}

impl<P: Copy + Default, const N: usize> FromIterator<P> for Received<P, N> {
    fn from_iter<I: IntoIterator<Item = P>>(iter: I) -> Self {
        let mut r = Self::new();
        for p in iter {
            r.push(p);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_n_and_counts_the_rest() {
        let r: Received<u32, 2> = [1, 2, 3, 4].into_iter().collect();
        assert_eq!(r.as_slice(), &[1, 2]);
        assert_eq!(r.overflow(), 2);
    }
}
