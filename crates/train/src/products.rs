//! Matrix products on row-major `f32` slices, single-threaded, with numerics that do not depend
//! on the CPU: every output element is the same chain of IEEE operations on every x86-64
//! machine, whichever vector width runs it.
//!
//! `C[i, j] = fma(A[i, k-1], B[k-1, j], ... fma(A[i, 1], B[1, j], fma(A[i, 0], B[0, j], 0)))`:
//! `p` ascending, one fused multiply-add (one rounding) per step, in every path (AVX-512's and
//! AVX2's `vfmadd`, the portable path's `f32::mul_add`, exact too). The vectors run across
//! `j`, never across `p`, so a wider register computes more output elements at once and each
//! one exactly as one lane would, and no block size follows the cache (the gemm crate under
//! burn-flex sizes its `k` blocks by the CPU's caches and adds each block's partial sum into
//! `C`, which is why training's bits differed between two machines of the same kind while
//! inference's did not). [`pulp::Arch`] picks AVX-512, AVX2 or the portable path at run time
//! on a baseline build; tests check the wide paths against the portable one bit for bit, and
//! `ACTIVEPOSE_PORTABLE_LANES=1` makes the whole process take the portable path (the README's
//! test command can be run both ways).
//!
//! Each block of four output rows (five when five are left: five acting agents) is first
//! packed (`p`-major), then swept in tiles of those rows by four vectors of columns (sixteen accumulators in registers; two vectors where
//! there are 16 registers, not 32). Four by two was half as fast on AVX-512: too few
//! independent sums to hide the multiply-add's latency.
//!
//! Threads: these products never split work over threads themselves. The trainer splits a
//! minibatch over the threads, one part each, so two products never compete for the same
//! cores (burn-flex's products each took every thread, inside each part: nested parallelism).
//! Splitting each large product by output rows as well (which changes no bit) measured 12 %
//! slower on the 2-core machine (docs/training.md).

use std::cell::RefCell;
use std::sync::OnceLock;

use pulp::{Arch, Simd, WithSimd};

/// A read-only matrix over a slice: `rows x cols`, element `(r, c)` at
/// `data[r * row_stride + c * col_stride]`. A row-major matrix has `col_stride == 1`; its
/// transpose ([`MatRef::t`]) swaps the strides and reads the same slice.
#[derive(Debug, Clone, Copy)]
pub struct MatRef<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> MatRef<'a> {
    /// The row-major `rows x cols` matrix of `data`.
    ///
    /// # Panics
    /// When `data` does not hold `rows * cols` values.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert_eq!(
            data.len(),
            rows * cols,
            "a {rows} x {cols} matrix needs {} values",
            rows * cols
        );
        Self { data, rows, cols, row_stride: cols, col_stride: 1 }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
        }
    }

    /// Columns `start..start + width` (no copy).
    ///
    /// # Panics
    /// When the columns are not all inside the matrix.
    pub fn columns(self, start: usize, width: usize) -> Self {
        assert!(start + width <= self.cols, "columns {start}..{} of {}", start + width, self.cols);
        let offset = start * self.col_stride;
        Self { data: &self.data[offset.min(self.data.len())..], cols: width, ..self }
    }

    /// Rows `start..start + height` (no copy).
    ///
    /// # Panics
    /// When the rows are not all inside the matrix.
    pub fn rows_range(self, start: usize, height: usize) -> Self {
        assert!(start + height <= self.rows, "rows {start}..{} of {}", start + height, self.rows);
        let offset = start * self.row_stride;
        Self { data: &self.data[offset.min(self.data.len())..], rows: height, ..self }
    }

    /// The values row by row, when the view is one contiguous run (a whole row-major
    /// matrix, or rows of one); `None` for a transpose or a column cut.
    pub fn as_contiguous(&self) -> Option<&'a [f32]> {
        let rows_whole = self.col_stride == 1 || self.cols <= 1;
        let packed = self.row_stride == self.cols || self.rows <= 1;
        (rows_whole && packed).then(|| &self.data[..self.rows * self.cols])
    }

    /// Element `(r, c)`.
    #[inline(always)]
    fn at(&self, r: usize, c: usize) -> f32 {
        self.data[r * self.row_stride + c * self.col_stride]
    }

    /// Whether the rows are contiguous runs (`col_stride == 1`).
    fn rows_contiguous(&self) -> bool {
        self.col_stride == 1 || self.cols <= 1
    }
}

/// `out = a b` (`a` `[m, k]`, `b` `[k, n]`, `out` `[m, n]` row-major, overwritten). Either
/// operand may be a transposed or column-cut view; a right operand whose rows are not
/// contiguous is first copied into a per-thread buffer (its transpose, row-major).
///
/// # Panics
/// When the shapes do not fit.
pub fn matmul_into(out: &mut [f32], a: MatRef<'_>, b: MatRef<'_>) {
    assert_eq!(a.cols, b.rows, "a [{}, {}] times b [{}, {}]", a.rows, a.cols, b.rows, b.cols);
    assert_eq!(out.len(), a.rows * b.cols, "the output holds [{}, {}]", a.rows, b.cols);
    if b.rows_contiguous() {
        run(out, a, b.data, b.row_stride, b.cols, lanes());
    } else {
        SCRATCH.with(|scratch| {
            let mut scratch = scratch.borrow_mut();
            scratch.clear();
            scratch.reserve(b.rows * b.cols);
            for r in 0..b.rows {
                scratch.extend((0..b.cols).map(|c| b.at(r, c)));
            }
            run(out, a, &scratch, b.cols, b.cols, lanes());
        });
    }
}

/// `a b` as a new row-major vector of `a.rows() * b.cols()` values.
pub fn matmul(a: MatRef<'_>, b: MatRef<'_>) -> Vec<f32> {
    let mut out = zeroed(a.rows * b.cols);
    matmul_into(&mut out, a, b);
    out
}

thread_local! {
    /// The right operand copied row-major when it is a transposed view.
    static SCRATCH: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// `len` zeros, written into plainly allocated memory rather than asked of the allocator as
/// zeroed memory (which it may serve from fresh pages). Measured level with `vec![0.0; len]`
/// on the step (docs/training.md, "The products"); kept as the kernel's one way to make a
/// zeroed buffer.
pub(crate) fn zeroed(len: usize) -> Vec<f32> {
    let mut values = Vec::with_capacity(len);
    values.resize(len, 0.0);
    values
}

/// Which instructions the products use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lanes {
    /// The widest this CPU has (AVX-512, AVX2 or scalar), chosen at run time.
    Widest,
    /// One value at a time, on every CPU.
    Portable,
}

/// The lanes of this process: [`Lanes::Portable`] when `ACTIVEPOSE_PORTABLE_LANES` is `1`,
/// else [`Lanes::Widest`] (read once).
pub fn lanes() -> Lanes {
    static LANES: OnceLock<Lanes> = OnceLock::new();
    *LANES.get_or_init(|| match std::env::var("ACTIVEPOSE_PORTABLE_LANES").as_deref() {
        Ok("1") => Lanes::Portable,
        _ => Lanes::Widest,
    })
}

/// `out = a b` with `b` row-major of row stride `b_stride` and `n` columns, on `lanes`.
fn run(out: &mut [f32], a: MatRef<'_>, b: &[f32], b_stride: usize, n: usize, lanes: Lanes) {
    if a.rows == 0 || n == 0 {
        return;
    }
    if a.cols == 0 {
        out.fill(0.0);
        return;
    }
    let product = Product { out, a, b, b_stride, n };
    match lanes {
        Lanes::Widest => Arch::new().dispatch(product),
        Lanes::Portable => product.with_simd(pulp::Scalar::new()),
    }
}

/// One product's operands, for [`pulp`]'s dispatch.
struct Product<'a> {
    out: &'a mut [f32],
    a: MatRef<'a>,
    b: &'a [f32],
    b_stride: usize,
    n: usize,
}

/// Output rows one tile covers.
const TILE_ROWS: usize = 4;

impl WithSimd for Product<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Product { out, a, b, b_stride, n } = self;
        let k = a.cols;
        // Taken out of the thread's buffer and put back, not used inside `with`: a closure
        // would not be inlined into this target-feature context (280 ms a step instead of 9).
        let mut packed = PACKED.with(RefCell::take);
        packed.resize((TILE_ROWS + 1) * k, 0.0);
        sweep(simd, out, &a, b, b_stride, n, &mut packed);
        PACKED.with(|buffer| buffer.replace(packed));
    }
}

thread_local! {
    /// The left operand's rows of one tile, packed `p`-major: `packed[p * R + r]`.
    static PACKED: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Every block of output rows: its left rows packed, then its tiles.
#[inline(always)]
fn sweep<S: Simd>(
    simd: S,
    out: &mut [f32],
    a: &MatRef<'_>,
    b: &[f32],
    b_stride: usize,
    n: usize,
    packed: &mut [f32],
) {
    let k = a.cols;
    let mut i = 0;
    while i < a.rows {
        // Blocks of four rows; five rows left go as one block (five agents acting: one
        // pass over the right operand, not two), which changes no bit.
        let left = a.rows - i;
        let rows = if left == TILE_ROWS + 1 { left } else { left.min(TILE_ROWS) };
        let packed = &mut packed[..rows * k];
        for (p, column) in packed.chunks_exact_mut(rows).enumerate() {
            for (r, slot) in column.iter_mut().enumerate() {
                *slot = a.at(i + r, p);
            }
        }
        let tile = Tile { b, b_stride, n, i0: i };
        match rows {
            5 => tile_rows::<S, 5>(simd, out, packed, &tile),
            4 => tile_rows::<S, 4>(simd, out, packed, &tile),
            3 => tile_rows::<S, 3>(simd, out, packed, &tile),
            2 => tile_rows::<S, 2>(simd, out, packed, &tile),
            _ => tile_rows::<S, 1>(simd, out, packed, &tile),
        }
        i += rows;
    }
}

/// Where one block of output rows reads and writes.
struct Tile<'a> {
    b: &'a [f32],
    b_stride: usize,
    n: usize,
    i0: usize,
}

/// Output rows `i0..i0 + R` (their left rows in `packed`), across all columns: tiles of four
/// vectors (two without 32 registers), then two, then one, then a part.
#[inline(always)]
fn tile_rows<S: Simd, const R: usize>(simd: S, out: &mut [f32], packed: &[f32], t: &Tile<'_>) {
    let lanes = S::F32_LANES;
    let mut j = 0;
    // Four vectors wide where the registers hold the sixteen accumulators (AVX-512's 32),
    // else two (AVX2's 16); the bits are the same either way.
    if S::REGISTER_COUNT >= 32 {
        while j + 4 * lanes <= t.n {
            tile::<S, R, 4>(simd, out, packed, t, j, lanes);
            j += 4 * lanes;
        }
    }
    while j + 2 * lanes <= t.n {
        tile::<S, R, 2>(simd, out, packed, t, j, lanes);
        j += 2 * lanes;
    }
    while j + lanes <= t.n {
        tile::<S, R, 1>(simd, out, packed, t, j, lanes);
        j += lanes;
    }
    if j < t.n {
        tile::<S, R, 1>(simd, out, packed, t, j, t.n - j);
    }
}

/// One tile: `R` rows, `V` vectors of columns from `j0` (the last one `width` wide, `width <=
/// lanes`), each element `acc = fma(a, b, acc)` over `p` in ascending order.
#[inline(always)]
fn tile<S: Simd, const R: usize, const V: usize>(
    simd: S,
    out: &mut [f32],
    packed: &[f32],
    t: &Tile<'_>,
    j0: usize,
    width: usize,
) {
    let lanes = S::F32_LANES;
    let span = (V - 1) * lanes + width;
    let mut acc = [[simd.splat_f32s(0.0); V]; R];
    for (p, a_p) in packed.chunks_exact(R).enumerate() {
        let start = p * t.b_stride + j0;
        let row = &t.b[start..start + span];
        let mut bv = [simd.splat_f32s(0.0); V];
        for (v, slot) in bv.iter_mut().enumerate() {
            let part = &row[v * lanes..(v * lanes + lanes).min(span)];
            *slot = if part.len() == lanes {
                S::as_simd_f32s(part).0[0]
            } else {
                simd.partial_load_f32s(part)
            };
        }
        for (acc_row, &a) in acc.iter_mut().zip(a_p) {
            let av = simd.splat_f32s(a);
            for (acc, bv) in acc_row.iter_mut().zip(bv) {
                *acc = simd.mul_add_f32s(av, bv, *acc);
            }
        }
    }
    for (r, acc_row) in acc.iter().enumerate() {
        let start = (t.i0 + r) * t.n + j0;
        let row = &mut out[start..start + span];
        for (v, acc) in acc_row.iter().enumerate() {
            let part = &mut row[v * lanes..(v * lanes + lanes).min(span)];
            if part.len() == lanes {
                S::as_mut_simd_f32s(part).0[0] = *acc;
            } else {
                simd.partial_store_f32s(part, *acc);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values with many significant bits, so that a different order of operations shows.
    fn values(n: usize, seed: u32) -> Vec<f32> {
        let mut state = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        (0..n)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 17;
                state ^= state << 5;
                (state as f32 / u32::MAX as f32 - 0.5) * 3.7
            })
            .collect()
    }

    /// The definition: each element's sum, in the documented order, one value at a time.
    fn reference(a: MatRef<'_>, b: MatRef<'_>) -> Vec<f32> {
        let mut out = Vec::with_capacity(a.rows * b.cols);
        for i in 0..a.rows {
            for j in 0..b.cols {
                let mut sum = 0.0f32;
                for p in 0..a.cols {
                    sum = a.at(i, p).mul_add(b.at(p, j), sum);
                }
                out.push(sum);
            }
        }
        out
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Shapes with every tail: rows not a multiple of the tile, columns not of any width.
    const SHAPES: [(usize, usize, usize); 8] = [
        (1, 1, 1),
        (5, 7, 3),
        (7, 128, 512),
        (13, 33, 80),
        (4, 64, 47),
        (175, 128, 1),
        (9, 3, 65),
        (3, 200, 31),
    ];

    #[test]
    fn every_path_gives_the_definitions_bits() {
        for (m, k, n) in SHAPES {
            let (a, b) = (values(m * k, 1), values(k * n, 2));
            let (a, b) = (MatRef::new(&a, m, k), MatRef::new(&b, k, n));
            let want = bits(&reference(a, b));
            for lanes in [Lanes::Widest, Lanes::Portable] {
                let mut out = vec![f32::NAN; m * n];
                run(&mut out, a, b.data, n, n, lanes);
                assert_eq!(bits(&out), want, "[{m}, {k}] x [{k}, {n}] on {lanes:?}");
            }
            // Every instruction set this CPU has, one by one.
            #[cfg(target_arch = "x86_64")]
            {
                let mut out = vec![f32::NAN; m * n];
                if let Some(v3) = pulp::x86::V3::try_new() {
                    Simd::vectorize(v3, Product { out: &mut out, a, b: b.data, b_stride: n, n });
                    assert_eq!(bits(&out), want, "[{m}, {k}] x [{k}, {n}] on AVX2");
                }
                if let Some(v4) = pulp::x86::V4::try_new() {
                    Simd::vectorize(v4, Product { out: &mut out, a, b: b.data, b_stride: n, n });
                    assert_eq!(bits(&out), want, "[{m}, {k}] x [{k}, {n}] on AVX-512");
                }
            }
        }
    }

    #[test]
    fn transposed_and_cut_views_read_the_right_elements() {
        let (m, k, n) = (6, 10, 9);
        let a_t = values(k * m, 3); // a stored as its transpose [k, m]
        let b_t = values(n * k, 4); // b stored as its transpose [n, k]
        let a = MatRef::new(&a_t, k, m).t();
        let b = MatRef::new(&b_t, n, k).t();
        let dense_a: Vec<f32> =
            (0..m).flat_map(|i| (0..k).map(move |p| (i, p))).map(|(i, p)| a.at(i, p)).collect();
        let dense_b: Vec<f32> =
            (0..k).flat_map(|p| (0..n).map(move |j| (p, j))).map(|(p, j)| b.at(p, j)).collect();
        let want = reference(MatRef::new(&dense_a, m, k), MatRef::new(&dense_b, k, n));
        assert_eq!(bits(&matmul(a, b)), bits(&want));
        // Column cuts of a wider matrix, on both sides.
        let wide = values(m * 20, 5);
        let cut = MatRef::new(&wide, m, 20).columns(7, k);
        let dense_cut: Vec<f32> =
            (0..m).flat_map(|i| wide[i * 20 + 7..i * 20 + 7 + k].to_vec()).collect();
        assert_eq!(
            bits(&matmul(cut, MatRef::new(&dense_b, k, n))),
            bits(&reference(MatRef::new(&dense_cut, m, k), MatRef::new(&dense_b, k, n)))
        );
        let wide_b = values(k * 30, 6);
        let cut_b = MatRef::new(&wide_b, k, 30).columns(11, n);
        let dense_cut_b: Vec<f32> =
            (0..k).flat_map(|p| wide_b[p * 30 + 11..p * 30 + 11 + n].to_vec()).collect();
        assert_eq!(
            bits(&matmul(MatRef::new(&dense_a, m, k), cut_b)),
            bits(&reference(MatRef::new(&dense_a, m, k), MatRef::new(&dense_cut_b, k, n)))
        );
        // A one-row right operand read as the transpose of a column (row stride 1).
        let column = values(n, 7);
        let one_row = MatRef::new(&column, n, 1).t();
        let left = values(m, 8);
        assert_eq!(
            bits(&matmul(MatRef::new(&left, m, 1), one_row)),
            bits(&reference(MatRef::new(&left, m, 1), MatRef::new(&column, 1, n)))
        );
        let rows = MatRef::new(&dense_b, k, n).rows_range(2, 5);
        assert_eq!(rows.at(0, 0).to_bits(), dense_b[2 * n].to_bits());
    }

    #[test]
    fn an_empty_inner_dimension_gives_zeros() {
        let mut out = vec![f32::NAN; 6];
        matmul_into(&mut out, MatRef::new(&[], 2, 0), MatRef::new(&[], 0, 3));
        assert_eq!(out, vec![0.0; 6]);
    }

    #[test]
    #[should_panic(expected = "a [2, 3] times b [4, 1]")]
    fn shapes_that_do_not_fit_are_refused() {
        matmul(MatRef::new(&[0.0; 6], 2, 3), MatRef::new(&[0.0; 4], 4, 1));
    }
}
