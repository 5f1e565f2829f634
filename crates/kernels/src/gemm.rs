//! Row-major single-precision GEMM on slices, over the `gemm` crate (the same kernels Burn's CPU
//! backend uses): `dst (m×n) = [dst +] op(lhs) · op(rhs)`.

/// A row-major matrix operand, optionally read transposed.
#[derive(Clone, Copy)]
pub struct Operand<'a> {
    /// The stored matrix, row-major.
    pub data: &'a [f32],
    /// Columns of the stored matrix.
    pub cols: usize,
    /// Use the transpose of the stored matrix.
    pub transposed: bool,
}

impl<'a> Operand<'a> {
    /// `data` as a matrix with `cols` columns.
    pub fn new(data: &'a [f32], cols: usize) -> Self {
        Operand { data, cols, transposed: false }
    }

    /// The same storage, read transposed.
    pub fn t(self) -> Self {
        Operand { transposed: !self.transposed, ..self }
    }

    /// (rows, columns) of the operand as used.
    fn shape(&self) -> (usize, usize) {
        let stored_rows = self.data.len() / self.cols.max(1);
        if self.transposed { (self.cols, stored_rows) } else { (stored_rows, self.cols) }
    }

    /// (row stride, column stride) of the operand as used.
    fn strides(&self) -> (isize, isize) {
        if self.transposed { (1, self.cols as isize) } else { (self.cols as isize, 1) }
    }
}

/// `dst (m×n, row-major) = [dst +] lhs (m×k) · rhs (k×n)`, the shapes read off the operands;
/// `threads > 1` splits the GEMM over the rayon pool.
pub fn gemm(dst: &mut [f32], accumulate: bool, lhs: Operand, rhs: Operand, threads: usize) {
    let ((m, k), (k_rhs, n)) = (lhs.shape(), rhs.shape());
    assert_eq!(lhs.data.len() % lhs.cols.max(1), 0, "gemm: left operand is not a whole matrix");
    assert_eq!(rhs.data.len() % rhs.cols.max(1), 0, "gemm: right operand is not a whole matrix");
    assert_eq!(k, k_rhs, "gemm: inner dimensions");
    assert_eq!(dst.len(), m * n, "gemm: destination size");
    let parallelism =
        if threads > 1 { ::gemm::Parallelism::Rayon(threads) } else { ::gemm::Parallelism::None };
    let (lhs_rs, lhs_cs) = lhs.strides();
    let (rhs_rs, rhs_cs) = rhs.strides();
    // SAFETY: the asserts above pin every slice to the extent its strides address; `dst` is a
    // unique borrow, so it aliases neither input.
    unsafe {
        ::gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            lhs.data.as_ptr(),
            lhs_cs,
            lhs_rs,
            rhs.data.as_ptr(),
            rhs_cs,
            rhs_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}
