//! A link packet's bytes as the network delivered them
//! (`master/from_slave`, `slave/from_master`): what the link relay hands
//! the receiving loop, which decodes and checks it (`teleop_link::wire`).

use iceoryx2::prelude::*;

use crate::header::stamped;

/// The largest frame a relay forwards; longer ones are refused (counted)
/// by the relay. Above the wire format's 112 bytes (v2; v1 had 72) so a
/// loop still sees, and counts, a frame of the wrong length or version.
pub const FRAME_CAPACITY: usize = 128;

/// The bytes of one received link packet, undecoded.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::WireFrame")]
pub struct WireFrame {
    /// The relay's sequence and delivery time (not the packet's own: those
    /// are inside `bytes`).
    pub header: crate::Header,
    /// Valid bytes in `bytes`.
    pub len: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The packet as received.
    pub bytes: [u8; FRAME_CAPACITY],
}

impl Default for WireFrame {
    fn default() -> Self {
        Self {
            header: crate::Header::default(),
            len: 0,
            reserved: 0,
            bytes: [0; FRAME_CAPACITY],
        }
    }
}

impl WireFrame {
    /// A frame holding `bytes`, or `None` if they exceed
    /// [`FRAME_CAPACITY`].
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        let mut f = Self::default();
        f.bytes.get_mut(..bytes.len())?.copy_from_slice(bytes);
        f.len = bytes.len() as u32;
        Some(f)
    }

    /// The received bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..(self.len as usize).min(FRAME_CAPACITY)]
    }
}

stamped!(WireFrame);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_keep_their_bytes_and_refuse_oversize() {
        let f = WireFrame::from_bytes(&[1, 2, 3]).unwrap();
        assert_eq!(f.as_bytes(), &[1, 2, 3]);
        assert!(WireFrame::from_bytes(&[0; FRAME_CAPACITY]).is_some());
        assert!(WireFrame::from_bytes(&[0; FRAME_CAPACITY + 1]).is_none());
        let mut bad = f;
        bad.len = u32::MAX;
        assert_eq!(bad.as_bytes().len(), FRAME_CAPACITY);
    }
}
