//! A fast hash for voxel keys: the default SipHash costs more than the rest
//! of a voxel-grid insert, and keys here come from our own arithmetic.

use std::hash::{BuildHasherDefault, Hasher};

#[derive(Default, Clone, Copy)]
pub struct VoxelHasher(u64);

impl Hasher for VoxelHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0.rotate_left(5) ^ b as u64).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

pub type VoxelMap<V> = std::collections::HashMap<u64, V, BuildHasherDefault<VoxelHasher>>;

/// Packs a voxel index (21 bits per axis, offset so negatives fit) into a key.
pub fn voxel_key(i: i32, j: i32, k: i32) -> u64 {
    let f = |v: i32| ((v + (1 << 20)) as u64) & 0x1f_ffff;
    f(i) | (f(j) << 21) | (f(k) << 42)
}
