//! Software prefetch of the next line's rows, where rows are too short for the hardware's own.
//!
//! A kernel reads a line's Q rows block by block, side by side: Q streams of `nx` cells each.
//! The hardware prefetchers learn a stream inside a 4 KiB page and start again after each jump;
//! rows of 128 f64 cells (1 KiB) end about when they have learnt them, and D3Q19 at 128^3 (19
//! such streams, read and written) waited on memory for a third of its time. The kernels then
//! ask for the next line's rows one line ahead, one request per cache line, into L2
//! (docs/performance.md, "Short rows").

/// In-place steps prefetch rows of up to this many bytes; longer ones are left to the hardware.
/// Measured (one thread, this project's 2-core AMD EPYC): D3Q19 rows of 128, 256 and 1024 f64
/// cells gained 50%, 33% and 10%; D2Q9 rows of 1024 cells 7%, of 2048 nothing, of 4096 lost 5%
/// (a line ahead is then 288 KiB, half of L2).
pub(crate) const IN_PLACE_ROW_BYTES: usize = 8 << 10;

/// The two-lattice pull prefetches its source rows up to this many bytes. Measured (D3Q19):
/// rows of 128 and 256 f64 cells gained 10% and 14%, of 512 nothing, of 1024 lost 10% (with its
/// destination rows allocating lines too, a line ahead crowds L2 sooner).
pub(crate) const PULL_ROW_BYTES: usize = 2 << 10;

/// Whether rows of `nx` values of `S` are at most `limit` bytes long.
#[inline(always)]
pub(crate) fn short_rows<S>(nx: usize, limit: usize) -> bool {
    nx * core::mem::size_of::<S>() <= limit
}

/// Two buffers' bytes from which the populations no longer fit the cache (the 32 MiB L3 of
/// the machine this was measured on, with room for the rest).
const BEYOND_CACHE_BYTES: u128 = 16 << 20;

/// Whether a step over one population buffer of `buffer_bytes` with rows of `nx` values of `S`
/// asks for its next lines: rows at most `row_limit` bytes long, and populations that no longer
/// fit the cache (two buffers of [`BEYOND_CACHE_BYTES`] or more; in cache the requests only
/// cost instructions: D2Q9 at 256^2 lost 5-10%).
pub(crate) fn wanted<S>(nx: usize, row_limit: usize, buffer_bytes: usize) -> bool {
    short_rows::<S>(nx, row_limit) && 2 * buffer_bytes as u128 >= BEYOND_CACHE_BYTES
}

/// Whether the block of `lanes` values that starts `k` values past a 64-byte aligned cell holds
/// the start of a cache line: one request per line, not one per block.
#[inline(always)]
pub(crate) fn opens_cache_line<S>(k: usize, lanes: usize) -> bool {
    let size = core::mem::size_of::<S>();
    (k * size) % 64 < lanes * size
}

/// Asks for the cache line that holds the value `offset` places past the start of `row` (which
/// may lie beyond `row`: nothing is read, and an address outside the buffer costs one wasted
/// request). A no-op where the architecture has no stable prefetch intrinsic.
#[inline(always)]
pub(crate) fn prefetch<S>(row: &[S], offset: usize) {
    let address = row.as_ptr().wrapping_add(offset).cast::<i8>();
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    // SAFETY: PREFETCHT1 is a hint: it reads and writes nothing architecturally and never
    // faults, whatever the address; it needs SSE, which every x86-64 CPU has.
    unsafe {
        core::arch::x86_64::_mm_prefetch::<{ core::arch::x86_64::_MM_HINT_T1 }>(address)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = address;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_request_per_cache_line() {
        // f64 blocks of four: every other block opens a line; blocks of eight: every block.
        let opened: Vec<bool> = (0..4).map(|b| opens_cache_line::<f64>(4 * b, 4)).collect();
        assert_eq!(opened, [true, false, true, false]);
        assert!((0..4).all(|b| opens_cache_line::<f64>(8 * b, 8)));
        // f32 blocks of eight (32 bytes) and the scalar tail (one value).
        assert!(opens_cache_line::<f32>(16, 8) && !opens_cache_line::<f32>(8, 8));
        let tail: Vec<usize> = (0..16).filter(|&k| opens_cache_line::<f64>(k, 1)).collect();
        assert_eq!(tail, [0, 8]);
    }

    #[test]
    fn wanted_beyond_the_cache_only() {
        // D2Q9 f64 at 256^2 (two lattices 9.4 MB) and at 1024^2 (151 MB).
        let buffer = |n: usize| n * n * 9 * 8;
        assert!(!wanted::<f64>(256, PULL_ROW_BYTES, buffer(256)));
        assert!(wanted::<f64>(1024, IN_PLACE_ROW_BYTES, buffer(1024)));
        assert!(!wanted::<f64>(1024, PULL_ROW_BYTES, buffer(1024)));
    }

    #[test]
    fn short_rows_by_bytes() {
        assert!(short_rows::<f64>(1024, IN_PLACE_ROW_BYTES));
        assert!(!short_rows::<f64>(1025, IN_PLACE_ROW_BYTES));
        assert!(short_rows::<f32>(512, PULL_ROW_BYTES) && !short_rows::<f32>(513, PULL_ROW_BYTES));
    }

    #[test]
    fn prefetch_past_the_end_reads_nothing() {
        let row = [1.0f64; 4];
        prefetch(&row, 1 << 20);
        prefetch(&row[..0], 0);
        assert_eq!(row, [1.0; 4]);
    }
}
