//! Gathering a particle's candidates from grid rows within h: portable, SSE, AVX2 and AVX-512 paths.

use super::*;

/// Entries of a run of adjacent cells: indices and positions (one slice per axis).
#[derive(Clone, Copy, Debug)]
pub struct Row<'a> {
    /// Indices of the entries' points (particles or samples).
    pub index: &'a [u32],
    /// x coordinates of the entries (m).
    pub x: &'a [f32],
    /// y coordinates of the entries (m).
    pub y: &'a [f32],
    /// z coordinates of the entries (m).
    pub z: &'a [f32],
}

/// Gathers the entries of `grid` within √`h2` of `xi` (except `skip`) into the candidates
/// `(cand, cand_r2)` (indices, squared distances) and returns their number; `rows` from
/// [`Grid::stencil_rows`], or `None` to walk cell by cell.
#[inline(always)]
pub(super) fn gather(
    grid: &Grid,
    rows: Option<&[(u32, u32)]>,
    xi: Vec3,
    (skip, h2): (u32, f32),
    periodic: &Periodic,
    (cand, cand_r2): (&mut Vec<u32>, &mut Vec<f32>),
) -> usize {
    let mut n = 0usize;
    let mut take = |row: Row<'_>| {
        let len = row.index.len();
        if len == 0 {
            return;
        }
        if cand.len() < n + len {
            cand.resize(n + len + 256, 0);
            cand_r2.resize(n + len + 256, 0.0);
        }
        let (cj, cr) = (&mut cand[n..n + len], &mut cand_r2[n..n + len]);
        if !periodic.any {
            n += open_row(row, xi, h2, skip, cj, cr);
            return;
        }
        // Squared distances of the whole row first (a loop over slices that vectorises)...
        for (k, r2) in cr.iter_mut().enumerate() {
            let xj = Vec3::new(row.x[k], row.y[k], row.z[k]);
            *r2 = periodic.delta(xi, xj).length_squared();
        }
        n += compact(row.index, cj, cr, h2, skip);
    };
    match rows {
        Some(rows) => {
            for &r in rows {
                take(grid.row(r));
            }
        }
        None => grid.for_each_near_slice(xi, take),
    }
    n
}

/// How [`gather`] tests one row of candidates of an open (non-periodic) domain: keeps those
/// within √`h2` of `xi` (except `skip`) in front of `cj`/`cr` and returns how many. On x86-64
/// the widest of AVX-512, AVX2 and SSE (part of the baseline) that the CPU has
/// ([`row_test`]); elsewhere plain loops that the compiler vectorises (NEON on aarch64). All
/// compute the same squared distances (no fused multiply-add), so they keep the same
/// neighbours.
#[inline(always)]
fn open_row(row: Row<'_>, xi: Vec3, h2: f32, skip: u32, cj: &mut [u32], cr: &mut [f32]) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        match row_test() {
            // SAFETY: the CPU has AVX-512F (`row_test` checked it; the answer is cached).
            RowTest::Avx512 => unsafe { gather_open_avx512(row, xi, h2, skip, cj, cr) },
            // SAFETY: the CPU has AVX2 (`row_test` checked it).
            RowTest::Avx2 => unsafe { gather_open_avx2(row, xi, h2, skip, cj, cr) },
            RowTest::Sse => gather_open_sse(row, xi, h2, skip, cj, cr),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let len = row.index.len();
        for (((r2, &x), &y), &z) in cr[..len].iter_mut().zip(row.x).zip(row.y).zip(row.z) {
            let (dx, dy, dz) = (xi.x - x, xi.y - y, xi.z - z);
            *r2 = dx * dx + dy * dy + dz * dz;
        }
        compact(row.index, &mut cj[..len], &mut cr[..len], h2, skip)
    }
}

/// The instruction set of [`open_row`] on this machine, by name (see
/// [`crate::diagnostics::neighbour_row_test`]).
pub(crate) fn row_test_name() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        match row_test() {
            RowTest::Avx512 => "avx512",
            RowTest::Avx2 => "avx2",
            RowTest::Sse => "sse",
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "portable"
    }
}

/// The instruction sets of [`open_row`]'s x86-64 paths, widest last.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum RowTest {
    /// Four candidates per instruction (the x86-64 baseline).
    Sse,
    /// Eight, packed through a permutation table.
    Avx2,
    /// Sixteen, packed by `vcompress`.
    Avx512,
}

/// The path [`open_row`] takes: the widest the CPU has, capped by the environment variable
/// `BEVY_VISCOUS_SPH_ROW_TEST` (`sse`, `avx2` or `avx512`), which measures on one machine the
/// paths that other CPUs take (the benchmark's portable-speed rows). Read once.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) fn row_test() -> RowTest {
    static TEST: std::sync::OnceLock<RowTest> = std::sync::OnceLock::new();
    *TEST.get_or_init(|| {
        let has = if std::arch::is_x86_feature_detected!("avx512f") {
            RowTest::Avx512
        } else if std::arch::is_x86_feature_detected!("avx2") {
            RowTest::Avx2
        } else {
            RowTest::Sse
        };
        let cap = match std::env::var("BEVY_VISCOUS_SPH_ROW_TEST").as_deref() {
            Ok("sse") => RowTest::Sse,
            Ok("avx2") => RowTest::Avx2,
            _ => RowTest::Avx512,
        };
        has.min(cap)
    })
}

/// The row's length, after checking that its arrays and the outputs `cj`, `cr` are long
/// enough for it (the invariant the SIMD row tests' unchecked loads and stores rely on).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn checked_row_len(row: &Row<'_>, cj: &[u32], cr: &[f32]) -> usize {
    let len = row.index.len();
    assert!(row.x.len() == len && row.y.len() == len && row.z.len() == len);
    assert!(cj.len() >= len && cr.len() >= len);
    len
}

/// The candidates `k..` of `row` after the vector blocks, one at a time, kept (except `skip`)
/// at the cursor `m` onwards; returns the cursor after them.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn row_tail(
    row: Row<'_>,
    xi: Vec3,
    (h2, skip): (f32, u32),
    (cj, cr): (&mut [u32], &mut [f32]),
    k: usize,
    mut m: usize,
) -> usize {
    for b in k..row.index.len() {
        let (dx, dy, dz) = (xi.x - row.x[b], xi.y - row.y[b], xi.z - row.z[b]);
        let r2 = dx * dx + dy * dy + dz * dz;
        let j = row.index[b];
        cj[m] = j;
        cr[m] = r2;
        m += ((r2 < h2) & (j != skip)) as usize;
    }
    m
}

/// The open-domain case of [`gather`]'s row loop with SSE (part of the x86-64 baseline): four
/// squared distances per instruction and a `movmskps` bit mask of those inside √`h2`; every
/// lane is written and the cursor advances past the kept ones. Writes the kept candidates
/// (except `skip`) to the front of `cj`/`cr` (each at least the row's length) and returns how
/// many.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn gather_open_sse(
    row: Row<'_>,
    xi: Vec3,
    h2: f32,
    skip: u32,
    cj: &mut [u32],
    cr: &mut [f32],
) -> usize {
    use std::arch::x86_64::*;
    let len = checked_row_len(&row, cj, cr);
    let mut m = 0usize;
    let mut k = 0usize;
    // SAFETY: SSE and SSE2 are part of the x86-64 baseline, so the intrinsics are available;
    // the loads read k..k + 4 ≤ len of slices of length len (checked by `checked_row_len`), the store
    // writes the four f32 of `lanes`, and the unchecked writes go to m ≤ k + l < len ≤ the
    // lengths of `cj`, `cr` (m grows by at most one per lane read).
    unsafe {
        let (px, py, pz, ph) = (
            _mm_set1_ps(xi.x),
            _mm_set1_ps(xi.y),
            _mm_set1_ps(xi.z),
            _mm_set1_ps(h2),
        );
        while k + 4 <= len {
            let (x, y, z) = (
                _mm_loadu_ps(row.x.as_ptr().add(k)),
                _mm_loadu_ps(row.y.as_ptr().add(k)),
                _mm_loadu_ps(row.z.as_ptr().add(k)),
            );
            let (dx, dy, dz) = (_mm_sub_ps(px, x), _mm_sub_ps(py, y), _mm_sub_ps(pz, z));
            let r2 = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                _mm_mul_ps(dz, dz),
            );
            let mask = _mm_movemask_ps(_mm_cmplt_ps(r2, ph)) as u32;
            // All four lanes written and the cursor advanced past the kept ones, whatever
            // the mask: no data-dependent branch (one per lane measured 9 % more
            // neighbour-search time, one per block of four about 8 % more than none).
            let mut lanes = [0.0f32; 4];
            _mm_storeu_ps(lanes.as_mut_ptr(), r2);
            let js: &[u32; 4] = row.index[k..k + 4].try_into().unwrap();
            for (l, &j) in js.iter().enumerate() {
                *cj.get_unchecked_mut(m) = j;
                *cr.get_unchecked_mut(m) = lanes[l];
                m += (((mask >> l) & 1) as usize) & ((j != skip) as usize);
            }
            k += 4;
        }
    }
    row_tail(row, xi, (h2, skip), (cj, cr), k, m)
}

/// [`gather_open_sse`] sixteen candidates at a time with AVX-512F: the kept ones are packed
/// by `vcompress` and stored as a whole vector at the cursor, so no lane is visited one by
/// one. The same squared distances as the SSE path (no fused multiply-add), so both keep the
/// same neighbours.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn gather_open_avx512(
    row: Row<'_>,
    xi: Vec3,
    h2: f32,
    skip: u32,
    cj: &mut [u32],
    cr: &mut [f32],
) -> usize {
    use std::arch::x86_64::*;
    let len = checked_row_len(&row, cj, cr);
    let (px, py, pz, ph) = (
        _mm512_set1_ps(xi.x),
        _mm512_set1_ps(xi.y),
        _mm512_set1_ps(xi.z),
        _mm512_set1_ps(h2),
    );
    let skip = _mm512_set1_epi32(skip as i32);
    let mut m = 0usize;
    let mut k = 0usize;
    while k < len {
        // Lanes k..k + 16 that exist: all but in the last block.
        let live: __mmask16 = if k + 16 <= len {
            0xffff
        } else {
            ((1u32 << (len - k)) - 1) as __mmask16
        };
        // SAFETY: AVX-512F is enabled for this function; the masked loads read only the live
        // lanes, k..min(k + 16, len), of slices of length len (checked by `checked_row_len`); the masked
        // stores write the first popcount(keep) ≤ live lanes at m ≤ k, so within m..len,
        // inside `cj` and `cr` (each at least len long): the cursor m grows by at most one
        // per lane read.
        unsafe {
            let x = _mm512_maskz_loadu_ps(live, row.x.as_ptr().add(k));
            let y = _mm512_maskz_loadu_ps(live, row.y.as_ptr().add(k));
            let z = _mm512_maskz_loadu_ps(live, row.z.as_ptr().add(k));
            let j = _mm512_maskz_loadu_epi32(live, row.index.as_ptr().add(k) as *const i32);
            let (dx, dy, dz) = (
                _mm512_sub_ps(px, x),
                _mm512_sub_ps(py, y),
                _mm512_sub_ps(pz, z),
            );
            let r2 = _mm512_add_ps(
                _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)),
                _mm512_mul_ps(dz, dz),
            );
            let keep = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(live, r2, ph)
                & _mm512_cmpneq_epi32_mask(j, skip);
            let count = keep.count_ones() as usize;
            let store: __mmask16 = ((1u32 << count) - 1) as __mmask16;
            _mm512_mask_storeu_epi32(
                cj.as_mut_ptr().add(m) as *mut i32,
                store,
                _mm512_maskz_compress_epi32(keep, j),
            );
            _mm512_mask_storeu_ps(
                cr.as_mut_ptr().add(m),
                store,
                _mm512_maskz_compress_ps(keep, r2),
            );
            m += count;
        }
        k += 16;
    }
    m
}

/// For each 8-bit mask, the lanes whose bit is set, in order, then zeros: the permutation
/// that packs the kept lanes of an AVX2 vector to its front.
#[cfg(target_arch = "x86_64")]
static PACK8: [[u32; 8]; 256] = {
    let mut table = [[0u32; 8]; 256];
    let mut mask = 0;
    while mask < 256 {
        let (mut lane, mut m) = (0, 0);
        while lane < 8 {
            if mask & (1 << lane) != 0 {
                table[mask][m] = lane as u32;
                m += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
};

/// [`gather_open_sse`] eight candidates at a time with AVX2: the kept lanes are packed to the
/// front by a permutation from [`PACK8`] and stored as a whole vector at the cursor. The same
/// squared distances as the SSE path (no fused multiply-add), so both keep the same neighbours.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) unsafe fn gather_open_avx2(
    row: Row<'_>,
    xi: Vec3,
    h2: f32,
    skip: u32,
    cj: &mut [u32],
    cr: &mut [f32],
) -> usize {
    use std::arch::x86_64::*;
    let len = checked_row_len(&row, cj, cr);
    let (px, py, pz, ph) = (
        _mm256_set1_ps(xi.x),
        _mm256_set1_ps(xi.y),
        _mm256_set1_ps(xi.z),
        _mm256_set1_ps(h2),
    );
    let skip_v = _mm256_set1_epi32(skip as i32);
    let mut m = 0usize;
    let mut k = 0usize;
    while k + 8 <= len {
        // SAFETY: AVX2 is enabled for this function; the loads read k..k + 8 ≤ len of slices
        // of length len (checked by `checked_row_len`); the stores write eight lanes at
        // m ≤ k, so within m..m + 8 ≤ len, inside `cj` and `cr` (each at least len long): the
        // cursor grows by at most one per lane read. Lanes past the kept ones are written
        // too and overwritten later or left past the returned count.
        unsafe {
            let x = _mm256_loadu_ps(row.x.as_ptr().add(k));
            let y = _mm256_loadu_ps(row.y.as_ptr().add(k));
            let z = _mm256_loadu_ps(row.z.as_ptr().add(k));
            let j = _mm256_loadu_si256(row.index.as_ptr().add(k) as *const __m256i);
            let (dx, dy, dz) = (
                _mm256_sub_ps(px, x),
                _mm256_sub_ps(py, y),
                _mm256_sub_ps(pz, z),
            );
            let r2 = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                _mm256_mul_ps(dz, dz),
            );
            let inside = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(r2, ph)) as u32;
            let is_skip =
                _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(j, skip_v))) as u32;
            // Stored whatever the mask (no data-dependent branch).
            let keep = inside & !is_skip;
            let perm = _mm256_loadu_si256(PACK8[keep as usize].as_ptr() as *const __m256i);
            _mm256_storeu_si256(
                cj.as_mut_ptr().add(m) as *mut __m256i,
                _mm256_permutevar8x32_epi32(j, perm),
            );
            _mm256_storeu_ps(cr.as_mut_ptr().add(m), _mm256_permutevar8x32_ps(r2, perm));
            m += keep.count_ones() as usize;
        }
        k += 8;
    }
    row_tail(row, xi, (h2, skip), (cj, cr), k, m)
}

/// ...then keeps, in front and in order, the candidates within √`h2` (except `skip`); returns
/// how many were kept. Eight candidates at a time give a bit mask (compiled to packed
/// compares), and only the set bits are visited, so the cost follows the ~30 neighbours kept
/// rather than the ~220 candidates tested. Writes never pass the reads (`m ≤ k`).
#[inline(always)]
fn compact(js: &[u32], cj: &mut [u32], cr: &mut [f32], h2: f32, skip: u32) -> usize {
    let len = js.len();
    let mut m = 0usize;
    let mut k = 0usize;
    while k + 8 <= len {
        let block: &[f32; 8] = cr[k..k + 8].try_into().unwrap();
        let mut mask = 0u32;
        for (l, &r2) in block.iter().enumerate() {
            mask |= ((r2 < h2) as u32) << l;
        }
        while mask != 0 {
            let b = k + mask.trailing_zeros() as usize;
            mask &= mask - 1;
            let j = js[b];
            cj[m] = j;
            cr[m] = cr[b];
            m += (j != skip) as usize;
        }
        k += 8;
    }
    for b in k..len {
        let (j, r2) = (js[b], cr[b]);
        cj[m] = j;
        cr[m] = r2;
        m += ((r2 < h2) & (j != skip)) as usize;
    }
    m
}

/// Appends the gathered candidates with their W and g: three plain loops over slices, so that
/// the square roots and divisions vectorise.
#[inline(always)]
pub(super) fn append(
    kernel: &Kernel,
    cand: &[u32],
    cand_r2: &[f32],
    idx: &mut Vec<u32>,
    w: &mut Vec<f32>,
    g: &mut Vec<f32>,
) {
    let base = idx.len();
    let n = cand.len();
    idx.extend_from_slice(cand);
    w.resize(base + n, 0.0);
    g.resize(base + n, 0.0);
    kernel.fill_pairs(cand_r2, &mut w[base..], &mut g[base..]);
}
