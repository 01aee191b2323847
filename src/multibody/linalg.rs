//! Dense factorizations in place, on the leading n×n block of a workspace matrix, so that the
//! solves of the hot paths allocate nothing.

use nalgebra::DMatrix;

/// LU with partial pivoting, P A = L U (L unit lower, stored below the diagonal; U on and above
/// it). `piv[k]` is the row swapped with row k at step k. Fails with (relative pivot, column)
/// when a pivot is below `rel_tol` times the largest entry of A.
// Inlined into its one caller, where the elimination loops are compiled for its use (called
// out of line, as the crate's split into code-generation units may leave it, it takes 14 %
// more instructions per multibody solve).
#[inline(always)]
pub(crate) fn lu_factor(
    a: &mut DMatrix<f64>,
    n: usize,
    piv: &mut [usize],
    rel_tol: f64,
) -> Result<(), (f64, usize)> {
    let mut scale = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            scale = scale.max(a[(i, j)].abs());
        }
    }
    if scale == 0.0 || !scale.is_finite() {
        return Err((0.0, 0));
    }
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in k + 1..n {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if best.is_nan() || best <= rel_tol * scale {
            return Err((best / scale, k));
        }
        piv[k] = p;
        if p != k {
            for j in 0..n {
                a.swap((k, j), (p, j));
            }
        }
        let inv = 1.0 / a[(k, k)];
        for i in k + 1..n {
            a[(i, k)] *= inv;
        }
        // Rank-one update of the trailing block, column by column on contiguous slices
        // (column-major storage with leading dimension `lda`).
        let lda = a.nrows();
        let data = a.as_mut_slice();
        let (left, right) = data.split_at_mut((k + 1) * lda);
        let lk = &left[k * lda + k + 1..k * lda + n];
        for j in 0..n - k - 1 {
            let col = &mut right[j * lda..j * lda + n];
            let akj = col[k];
            if akj != 0.0 {
                for (x, &l) in col[k + 1..n].iter_mut().zip(lk) {
                    *x -= l * akj;
                }
            }
        }
    }
    Ok(())
}

/// Solves A x = b in place with the factors of [`lu_factor`].
pub(crate) fn lu_solve(a: &DMatrix<f64>, n: usize, piv: &[usize], b: &mut [f64]) {
    for (k, &p) in piv.iter().enumerate().take(n) {
        b.swap(k, p);
    }
    // L y = P b (unit lower), column-oriented.
    for j in 0..n {
        let bj = b[j];
        if bj != 0.0 {
            for i in j + 1..n {
                b[i] -= a[(i, j)] * bj;
            }
        }
    }
    // U x = y.
    for j in (0..n).rev() {
        b[j] /= a[(j, j)];
        let bj = b[j];
        for i in 0..j {
            b[i] -= a[(i, j)] * bj;
        }
    }
}

/// Solves Aᵀ x = b in place with the factors of [`lu_factor`]: Aᵀ = Uᵀ Lᵀ P, so
/// Uᵀ y = b, Lᵀ z = y, x = Pᵀ z (the swaps undone in reverse order).
pub(crate) fn lu_solve_transpose(a: &DMatrix<f64>, n: usize, piv: &[usize], b: &mut [f64]) {
    // Uᵀ y = b: Uᵀ is lower triangular, row i of Uᵀ is column i of U.
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    // Lᵀ z = y: unit upper triangular, row i of Lᵀ is column i of L.
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s;
    }
    for k in (0..n).rev() {
        b.swap(k, piv[k]);
    }
}

/// Cholesky A = L Lᵀ of a symmetric positive definite matrix (lower triangle used and
/// overwritten by L). Fails with (relative pivot, column) when a pivot² is below `rel_tol`
/// times the largest diagonal entry (rank deficiency: redundant constraints).
pub(crate) fn cholesky_factor(
    a: &mut DMatrix<f64>,
    n: usize,
    rel_tol: f64,
) -> Result<(), (f64, usize)> {
    let scale = (0..n).map(|i| a[(i, i)].abs()).fold(0.0, f64::max);
    if scale == 0.0 || !scale.is_finite() {
        return Err((0.0, 0));
    }
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if d.is_nan() || d <= rel_tol * scale {
            return Err((d / scale, j));
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    Ok(())
}

/// Solves A x = b in place with the factor of [`cholesky_factor`].
pub(crate) fn cholesky_solve(a: &DMatrix<f64>, n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[(i, k)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn lu_and_cholesky_solve_random_systems() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for n in [1, 2, 7, 30] {
            let a = DMatrix::from_fn(n + 3, n, |_, _| rng.random_range(-1.0..1.0));
            let sq = a.rows(0, n).into_owned();
            let x = DVector::from_fn(n, |_, _| rng.random_range(-1.0..1.0));
            let b = &sq * &x;
            let bt = sq.transpose() * &x;
            let mut f = a.clone();
            let mut piv = vec![0; n];
            lu_factor(&mut f, n, &mut piv, 1e-14).unwrap();
            let mut y = b.clone();
            lu_solve(&f, n, &piv, y.as_mut_slice());
            assert!((&y - &x).amax() < 1e-9, "{n}");
            let mut yt = bt.clone();
            lu_solve_transpose(&f, n, &piv, yt.as_mut_slice());
            assert!((&yt - &x).amax() < 1e-9, "{n}");
            let spd = &sq * sq.transpose() + DMatrix::identity(n, n) * 0.1;
            let mut c = spd.clone();
            cholesky_factor(&mut c, n, 1e-14).unwrap();
            let mut z = &spd * &x;
            cholesky_solve(&c, n, z.as_mut_slice());
            assert!((&z - &x).amax() < 1e-9, "{n}");
        }
    }

    #[test]
    fn singular_matrices_are_refused() {
        let mut a = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0]);
        let mut piv = [0; 3];
        assert!(lu_factor(&mut a, 3, &mut piv, 1e-12).is_err());
        let mut s = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(cholesky_factor(&mut s, 2, 1e-12).is_err());
    }
}
