//! The fixed byte buffer under the serial framers (`asctec::codec::Framer`,
//! `pioneer::codec::Framer`): bytes are fed in, the buffer is aligned on
//! the next frame marker (a marker cut by the end of what arrived is
//! kept), and the framer drops what it has consumed, or one byte after a
//! bad frame so that a real marker inside it is found again. No
//! allocation, never panics.

/// A resynchronising buffer of `N` bytes.
#[derive(Debug, Clone)]
pub(crate) struct SyncBuffer<const N: usize> {
    buf: [u8; N],
    len: usize,
}

impl<const N: usize> SyncBuffer<N> {
    /// An empty buffer.
    pub(crate) const fn new() -> Self {
        Self {
            buf: [0; N],
            len: 0,
        }
    }

    /// Append as many of `bytes` as fit; returns how many were taken.
    pub(crate) fn feed(&mut self, bytes: &[u8]) -> usize {
        let n = bytes.len().min(N - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&bytes[..n]);
        self.len += n;
        n
    }

    /// The bytes held.
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// How many bytes are held.
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// Forget the first `n` bytes (all of them if fewer are held).
    pub(crate) fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }

    /// Drop everything before the first place `marker` starts, counting a
    /// prefix of it at the very end as a start; returns the bytes held then.
    pub(crate) fn align(&mut self, marker: &[u8]) -> usize {
        let data = self.bytes();
        let start = (0..data.len())
            .find(|&i| {
                let tail = &data[i..];
                let k = tail.len().min(marker.len());
                tail[..k] == marker[..k]
            })
            .unwrap_or(data.len());
        self.drop_front(start);
        self.len()
    }
}

impl<const N: usize> Default for SyncBuffer<N> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feed_takes_what_fits_and_drop_front_shifts() {
        let mut b = SyncBuffer::<4>::new();
        assert_eq!(b.feed(b"abc"), 3);
        assert_eq!(b.feed(b"def"), 1);
        assert_eq!(b.bytes(), b"abcd");
        b.drop_front(1);
        assert_eq!(b.bytes(), b"bcd");
        b.drop_front(10);
        assert_eq!((b.len(), b.bytes()), (0, &b""[..]));
    }

    #[test]
    fn align_finds_the_marker_and_keeps_a_cut_one() {
        let mut b = SyncBuffer::<16>::new();
        b.feed(b"xx>*>ab");
        assert_eq!(b.align(b">*>"), 5);
        assert_eq!(b.bytes(), b">*>ab");
        // Already aligned: nothing dropped.
        assert_eq!(b.align(b">*>"), 5);
        b.drop_front(1);
        assert_eq!(b.align(b">*>"), 0, "no marker: everything dropped");
        b.feed(b"zz>*");
        assert_eq!(b.align(b">*>"), 2, "a marker cut by the end is kept");
        assert_eq!(b.bytes(), b">*");
        b.drop_front(2);
        b.feed(b"q>");
        assert_eq!(b.align(b">*>"), 1);
        assert_eq!(b.bytes(), b">");
    }
}
