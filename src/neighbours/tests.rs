use super::*;

/// Grid neighbours equal brute-force neighbours, with and without periodic axes.
#[test]
fn grid_matches_brute_force() {
    for periodic in [[false; 3], [true, false, true]] {
        let domain = Domain {
            min: Vec3::ZERO,
            max: Vec3::new(1.0, 0.8, 0.5),
            periodic,
        };
        let h = 0.11;
        let kernel = Kernel::cubic(h);
        let per = Periodic::new(&domain);
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 33) as f32 / (1u64 << 31) as f32
        };
        let pts: Vec<Vec3> = (0..700)
            .map(|_| Vec3::new(rnd(), rnd() * 0.8, rnd() * 0.5))
            .collect();
        let mut grid = Grid::new(&domain, h);
        grid.build(&pts);
        let mut lists = NeighbourLists::default();
        lists.build(&pts, &grid, &[], &kernel, &per);
        for i in 0..pts.len() {
            let mut brute: Vec<u32> = (0..pts.len() as u32)
                .filter(|&j| j as usize != i && per.delta(pts[i], pts[j as usize]).length() < h)
                .collect();
            let mut got = lists.of(i).fluid.to_vec();
            brute.sort();
            got.sort();
            assert_eq!(brute, got, "particle {i}, periodic {periodic:?}");
        }
    }
}

/// One grid rebuilt from point sets that move, grow, shrink and leave (the range-limited
/// rewrite of the cell starts) gives the same cells as a grid built once from each.
#[test]
fn rebuilt_grid_matches_a_fresh_one() {
    let domain = Domain {
        min: Vec3::ZERO,
        max: Vec3::new(3.0, 2.0, 2.5),
        periodic: [false; 3],
    };
    let h = 0.1;
    let mut seed = 99u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 33) as f32 / (1u64 << 31) as f32
    };
    // A clump at several places and sizes, an empty set, points outside the domain.
    let sets: Vec<Vec<Vec3>> = [
        (Vec3::new(0.5, 0.5, 0.5), 300),
        (Vec3::new(2.2, 1.4, 1.9), 500),
        (Vec3::new(1.0, 0.2, 0.3), 40),
        (Vec3::ZERO, 0),
        (Vec3::new(1.5, 1.0, 1.2), 200),
        (Vec3::new(9.0, 9.0, 9.0), 50),
        (Vec3::new(0.1, 1.8, 2.3), 120),
    ]
    .iter()
    .map(|&(c, n)| {
        (0..n)
            .map(|_| c + Vec3::new(rnd(), rnd(), rnd()) * 0.4)
            .collect()
    })
    .collect();
    let mut reused = Grid::new(&domain, h);
    for pts in &sets {
        reused.build(pts);
        let mut fresh = Grid::new(&domain, h);
        fresh.build(pts);
        assert_eq!(reused.cell_start, fresh.cell_start);
        assert_eq!(reused.entries, fresh.entries);
        // And both are the plain definition: start(c) = points in cells below c.
        let mut below = vec![0u32; reused.cell_start.len()];
        for &c in reused.cell_of.iter().filter(|&&c| c != OUTSIDE) {
            for b in &mut below[c as usize + 1..] {
                *b += 1;
            }
        }
        assert_eq!(reused.cell_start, below);
    }
}

/// The SSE, AVX2 and AVX-512 row tests keep the same candidates in the same order, with
/// the same squared distances, for every row length up to 40 (both block tails).
#[cfg(target_arch = "x86_64")]
#[test]
fn row_tests_agree() {
    let mut seed = 777u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 33) as f32 / (1u64 << 31) as f32
    };
    let xi = Vec3::new(0.5, 0.5, 0.5);
    let h2 = 0.3f32 * 0.3;
    let mut kept_any = 0;
    for len in 0..41usize {
        let index: Vec<u32> = (0..len as u32).map(|k| 3 * k + 1).collect();
        let (x, y, z): (Vec<f32>, Vec<f32>, Vec<f32>) =
            (0..len).map(|_| (rnd(), rnd(), rnd())).fold(
                (vec![], vec![], vec![]),
                |(mut a, mut b, mut c), (p, q, r)| {
                    a.push(p);
                    b.push(q);
                    c.push(r);
                    (a, b, c)
                },
            );
        let row = Row {
            index: &index,
            x: &x,
            y: &y,
            z: &z,
        };
        let skip = if len > 2 { index[2] } else { u32::MAX };
        let (mut j1, mut r1) = (vec![0u32; len], vec![0f32; len]);
        let m1 = gather_open_sse(row, xi, h2, skip, &mut j1, &mut r1);
        kept_any += m1;
        if std::arch::is_x86_feature_detected!("avx2") {
            let (mut j2, mut r2) = (vec![0u32; len], vec![0f32; len]);
            // SAFETY: AVX2 detected.
            let m2 = unsafe { gather_open_avx2(row, xi, h2, skip, &mut j2, &mut r2) };
            assert_eq!(
                (&j1[..m1], &r1[..m1]),
                (&j2[..m2], &r2[..m2]),
                "AVX2, {len} candidates"
            );
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            let (mut j2, mut r2) = (vec![0u32; len], vec![0f32; len]);
            // SAFETY: AVX-512F detected.
            let m2 = unsafe { gather_open_avx512(row, xi, h2, skip, &mut j2, &mut r2) };
            assert_eq!(
                (&j1[..m1], &r1[..m1]),
                (&j2[..m2], &r2[..m2]),
                "row of {len}"
            );
        }
        // Against the plain definition.
        let want: Vec<u32> = (0..len)
            .filter(|&k| {
                let d = xi - Vec3::new(x[k], y[k], z[k]);
                (d.x * d.x + d.y * d.y) + d.z * d.z < h2 && index[k] != skip
            })
            .map(|k| index[k])
            .collect();
        assert_eq!(&j1[..m1], &want[..], "row of {len}");
    }
    assert!(kept_any > 50, "the rows kept {kept_any} candidates");
}

/// Boundary samples split into a resting and a moving grid give every particle the same
/// boundary neighbours (indices and W) as one grid of all samples: at the start, after the
/// moving body's samples moved (only its grid re-sorted), and after a resting body was
/// removed. With no moving body the lists are the same in the same order.
#[test]
fn resting_and_moving_boundary_grids_find_every_sample() {
    use crate::boundary::{BodyKind, BoundarySamples};
    let domain = Domain::new(Vec3::ZERO, Vec3::new(1.0, 0.8, 0.6));
    let h = 0.1;
    let (kernel, per) = (Kernel::cubic(h), Periodic::new(&domain));
    let mut seed = 4242u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 33) as f32 / (1u64 << 31) as f32
    };
    let mut cloud = |n: usize, lo: Vec3, size: Vec3| -> Vec<Vec3> {
        (0..n)
            .map(|_| lo + size * Vec3::new(rnd(), rnd(), rnd()))
            .collect()
    };
    let fluid = cloud(600, Vec3::ZERO, Vec3::new(1.0, 0.8, 0.6));
    let mut samples = BoundarySamples::default();
    let body = |pts: Vec<Vec3>| pts.into_iter().map(|p| (p, Vec3::Y, 1e-3, 0.0));
    for (kind, lo) in [
        (BodyKind::Static, Vec3::new(0.0, 0.0, 0.0)),
        (BodyKind::Dynamic, Vec3::new(0.4, 0.3, 0.2)),
        (BodyKind::Static, Vec3::new(0.6, 0.0, 0.3)),
    ] {
        let pts = cloud(300, lo, Vec3::splat(0.35));
        samples.add_body(None, kind, 0.0, body(pts));
    }
    let mut grid = Grid::new(&domain, h);
    grid.build(&fluid);
    let mut split = BoundaryGrids::new(&domain, h);
    let neighbours = |lists: &NeighbourLists, i: usize| {
        let n = lists.of(i);
        let mut v: Vec<(u32, u32)> = n
            .boundary
            .iter()
            .zip(n.boundary_w)
            .map(|(&k, w)| (k, w.to_bits()))
            .collect();
        v.sort_unstable();
        v
    };
    let check = |samples: &BoundarySamples, split: &BoundaryGrids, what: &str| {
        let mut one = Grid::new(&domain, h);
        one.build(samples.positions());
        let (mut a, mut b) = (NeighbourLists::default(), NeighbourLists::default());
        a.build(&fluid, &grid, &[&one], &kernel, &per);
        b.build(&fluid, &grid, &split.grids(), &kernel, &per);
        let mut pairs = 0;
        for i in 0..fluid.len() {
            assert_eq!(neighbours(&a, i), neighbours(&b, i), "particle {i}, {what}");
            pairs += a.of(i).boundary.len();
        }
        assert!(pairs > 1000, "{what}: only {pairs} fluid–sample pairs");
    };
    split.build(&samples, true);
    check(&samples, &split, "start");
    // The dynamic body moves: only the moving grid is re-sorted.
    for k in samples.bodies[1].samples.clone() {
        samples.position[k] += Vec3::new(0.13, -0.05, 0.07);
    }
    split.build(&samples, false);
    check(&samples, &split, "after the body moved");
    // A resting body goes: both are re-sorted.
    samples.remove_body(0);
    split.build(&samples, true);
    check(&samples, &split, "after a resting body was removed");
    // Only resting bodies: the same lists in the same order as one grid.
    samples.remove_body(0);
    split.build(&samples, true);
    let mut one = Grid::new(&domain, h);
    one.build(samples.positions());
    let (mut a, mut b) = (NeighbourLists::default(), NeighbourLists::default());
    a.build(&fluid, &grid, &[&one], &kernel, &per);
    b.build(&fluid, &grid, &split.grids(), &kernel, &per);
    for i in 0..fluid.len() {
        assert_eq!(a.of(i).boundary, b.of(i).boundary, "particle {i}");
    }
}
