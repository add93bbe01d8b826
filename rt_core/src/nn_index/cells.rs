//! The index's cell table: where each grid cell's candidates start and end, the cells stored in
//! 4×4×4 tiles and the tiles without any candidate left out.
//!
//! Why: most of the grid is empty (a back's surface band in its bounding box: ~7 % of the
//! cells of a 2 M-cell grid hold candidates), and one u32 offset per cell was 8 MB that a
//! query's lookup missed in the cache and the TLB. Here a tile's entry (4 bytes a tile: the
//! whole table is 128 KB for that grid) names one of the occupied tiles, each a base and 65
//! u16 starts (136 bytes): a lookup reads one word of a table that stays cached and one line.

use crate::error::Error;
use std::sync::Arc;

/// Edge of the cubic tiles (in cells) the grid is stored in.
pub const TILE: usize = 4;

/// Cells in a tile.
const TILE_CELLS: usize = TILE * TILE * TILE;

/// A tile's entry for a tile without candidates.
const EMPTY: u32 = u32::MAX;

/// Storage slot of cell (ix, iy, iz): cells are stored in 4×4×4 tiles, so the cells a sweep of
/// nearby queries touches share cache lines and pages (a row-major grid puts y-neighbours a
/// whole z-row apart, and ICP's pass becomes bound by cache misses).
#[inline]
pub fn cell_slot(ix: usize, iy: usize, iz: usize, dims: &[usize; 3]) -> usize {
    let (ty, tz) = (dims[1] / TILE, dims[2] / TILE);
    let tile = ((ix / TILE) * ty + iy / TILE) * tz + iz / TILE;
    tile * TILE_CELLS + ((ix % TILE) * TILE + iy % TILE) * TILE + iz % TILE
}

/// Inverse of [`cell_slot`].
pub fn slot_cell(slot: usize, dims: &[usize; 3]) -> [usize; 3] {
    let (ty, tz) = (dims[1] / TILE, dims[2] / TILE);
    let (tile, within) = (slot / TILE_CELLS, slot % TILE_CELLS);
    let (tx_, rest) = (tile / (ty * tz), tile % (ty * tz));
    let (ty_, tz_) = (rest / tz, rest % tz);
    let (lx, ly, lz) = (within / (TILE * TILE), (within / TILE) % TILE, within % TILE);
    [tx_ * TILE + lx, ty_ * TILE + ly, tz_ * TILE + lz]
}

/// An occupied tile: its first candidate and each cell's start relative to it (entry 64: the
/// tile's end). At most 64 × 256 (`max_candidates`' ceiling) candidates a tile: u16 holds them.
#[derive(Debug, Clone, Copy)]
struct Tile {
    base: u32,
    starts: [u16; TILE_CELLS + 1],
}

/// Each cell's candidate range (see the module doc). Clones share the table.
#[derive(Debug, Clone)]
pub struct CellTable {
    /// Per tile in storage order: its index in `tiles`, or [`EMPTY`].
    tile_of: Arc<[u32]>,
    tiles: Arc<[Tile]>,
}

impl CellTable {
    /// From one offset per slot in storage order plus the end (`offsets[s]..offsets[s + 1]`:
    /// slot s's candidates), a whole number of tiles. Errors when a tile holds more candidates
    /// than a u16 counts (never with `max_candidates` ≤ 256).
    pub fn from_offsets(offsets: &[u32]) -> Result<Self, Error> {
        let tiles_n = offsets.len().saturating_sub(1) / TILE_CELLS;
        let mut tile_of = Vec::with_capacity(tiles_n);
        let mut tiles = Vec::new();
        for t in 0..tiles_n {
            let cell = &offsets[t * TILE_CELLS..=(t + 1) * TILE_CELLS];
            let base = cell[0];
            if cell[TILE_CELLS] == base {
                tile_of.push(EMPTY);
                continue;
            }
            let mut starts = [0u16; TILE_CELLS + 1];
            for (s, &o) in starts.iter_mut().zip(cell) {
                *s = u16::try_from(o - base).map_err(|_| Error::Capacity {
                    what: "ICP index candidates in one 4×4×4 tile",
                    got: (o - base) as usize,
                    capacity: u16::MAX as usize,
                })?;
            }
            tile_of.push(tiles.len() as u32);
            tiles.push(Tile { base, starts });
        }
        Ok(Self { tile_of: tile_of.into(), tiles: tiles.into() })
    }

    /// The candidate range [a, b) of the cell in `slot` (empty for a cell of an empty tile).
    #[inline]
    pub fn range(&self, slot: usize) -> (usize, usize) {
        let (t, k) = (slot / TILE_CELLS, slot % TILE_CELLS);
        match self.tile_of.get(t) {
            Some(&i) if i != EMPTY => {
                let tile = &self.tiles[i as usize];
                let base = tile.base as usize;
                (base + tile.starts[k] as usize, base + tile.starts[k + 1] as usize)
            }
            _ => (0, 0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiled_slots_are_a_bijection() {
        let dims = [8, 12, 4];
        let mut seen = vec![false; 8 * 12 * 4];
        for ix in 0..8 {
            for iy in 0..12 {
                for iz in 0..4 {
                    let s = cell_slot(ix, iy, iz, &dims);
                    assert!(!seen[s]);
                    seen[s] = true;
                    assert_eq!(slot_cell(s, &dims), [ix, iy, iz]);
                }
            }
        }
    }

    #[test]
    fn ranges_are_the_offsets_with_empty_tiles_left_out() {
        // Three tiles: the first and last with candidates, the middle one empty.
        let mut offsets = vec![0u32];
        for slot in 0..3 * TILE_CELLS {
            let n = match slot / TILE_CELLS {
                1 => 0,
                _ => (slot % 5) as u32,
            };
            offsets.push(offsets[slot] + n);
        }
        let t = CellTable::from_offsets(&offsets).expect("table");
        assert_eq!(t.tiles.len(), 2);
        for slot in 0..3 * TILE_CELLS {
            let (a, b) = t.range(slot);
            if slot / TILE_CELLS == 1 {
                assert_eq!(a, b);
            } else {
                assert_eq!((a, b), (offsets[slot] as usize, offsets[slot + 1] as usize));
            }
        }
    }
}
