use super::*;
use std::f64::consts::PI;

fn grid(nx: usize, ny: usize, d: f64) -> Grid {
    Grid { nx, ny, dx: d, dy: d }
}

/// Hertz's pressure `p0 sqrt(1 - r^2/a^2)` on an `n x n` grid of spacing 1,
/// centred on node `(n/2, n/2)`.
fn hertz(n: usize, a: f64, p0: f64) -> Array2<f64> {
    let c = (n / 2) as f64;
    Array2::from_shape_fn((n, n), |(i, j)| {
        let r2 = (i as f64 - c).powi(2) + (j as f64 - c).powi(2);
        if r2 < a * a { p0 * (1.0 - r2 / (a * a)).sqrt() } else { 0.0 }
    })
}

/// Hertz's stresses on the axis at depth `z` (Johnson eq. 3.45):
/// `(sigma_r, sigma_z) / p0`.
fn hertz_axis(z: f64, a: f64, nu: f64) -> (f64, f64) {
    let s = z / a;
    let sigma_z = -1.0 / (1.0 + s * s);
    let sigma_r = -(1.0 + nu) * (1.0 - s * (1.0 / s).atan()) + 0.5 / (1.0 + s * s);
    (sigma_r, sigma_z)
}

#[test]
fn a_periodic_wave_has_its_closed_form_stresses() {
    // p = P0 + P1 cos(k x) on a periodic 64 x 8 grid: sigma_zz = -P0 -
    // P1 (1 + kz) e^(-kz) cos kx, sigma_xx = -(1 + 2 nu) P0 / 2 - P1 (1 -
    // kz) e^(-kz) cos kx, sigma_yy = -(1 + 2 nu) P0 / 2 - 2 nu P1 e^(-kz)
    // cos kx, sigma_xz = -P1 kz e^(-kz) sin kx, no other shear.
    let (nx, ny, d, nu) = (64, 8, 0.5e-6, 0.3);
    let (p0, p1) = (2e6, 1.5e6);
    let k = 2.0 * PI * 3.0 / (nx as f64 * d);
    let p = Array2::from_shape_fn((ny, nx), |(_, j)| p0 + p1 * (k * j as f64 * d).cos());
    let mut stress = HalfSpaceStress::new(p.view(), grid(nx, ny, d), Boundary::Periodic, nu).unwrap();
    for z in [0.2e-6, 1e-6, 4e-6] {
        let plane = stress.plane(z).unwrap();
        let e = (-k * z).exp();
        let lateral = -(1.0 + 2.0 * nu) * p0 / 2.0;
        for ((i, j), &zz) in plane.zz.indexed_iter() {
            let (c, s) = ((k * j as f64 * d).cos(), (k * j as f64 * d).sin());
            let close = |got: f64, want: f64| (got - want).abs() < 1e-9 * p0;
            assert!(close(zz, -p0 - p1 * (1.0 + k * z) * e * c), "zz at {z}");
            assert!(close(plane.xx[[i, j]], lateral - p1 * (1.0 - k * z) * e * c), "xx at {z}");
            assert!(close(plane.yy[[i, j]], lateral - 2.0 * nu * p1 * e * c), "yy at {z}");
            assert!(close(plane.xz[[i, j]], -p1 * k * z * e * s), "xz at {z}");
            assert!(close(plane.yz[[i, j]], 0.0) && close(plane.xy[[i, j]], 0.0));
        }
    }
}

#[test]
fn one_loaded_node_gives_the_cell_stresses_at_every_node() {
    // Pins the non-periodic layout: offsets, their signs and the padding.
    let (nx, ny, d, nu) = (12, 9, 1e-6, 0.25);
    let (i0, j0) = (3, 8);
    let mut p = Array2::zeros((ny, nx));
    p[[i0, j0]] = 1e6;
    let mut stress = HalfSpaceStress::new(p.view(), grid(nx, ny, d), Boundary::NonPeriodic, nu).unwrap();
    let z = 1.7e-6;
    let plane = stress.plane(z).unwrap();
    let fields = [
        (Component::Xx, &plane.xx),
        (Component::Yy, &plane.yy),
        (Component::Zz, &plane.zz),
        (Component::Yz, &plane.yz),
        (Component::Xz, &plane.xz),
        (Component::Xy, &plane.xy),
    ];
    for (c, field) in fields {
        for ((i, j), &got) in field.indexed_iter() {
            let (x, y) = ((j as f64 - j0 as f64) * d, (i as f64 - i0 as f64) * d);
            let want = 1e6 * kernels::cell(c, x, y, z, d, d, nu);
            assert!((got - want).abs() < 1e-9 * 1e6, "{c:?} at ({i}, {j}): {got} against {want}");
        }
    }
}

#[test]
fn hertz_stresses_on_the_axis_follow_the_closed_form_at_sixty_cells_across() {
    // a = 30 cells: 60 cells across the contact, in a domain 4.3 a wide.
    let (n, a, p0, nu) = (129, 30.0, 1e9, 0.3);
    let p = hertz(n, a, p0);
    let mut stress = HalfSpaceStress::new(p.view(), grid(n, n, 1.0), Boundary::NonPeriodic, nu).unwrap();
    let c = n / 2;
    let mut largest_shear: f64 = 0.0;
    let mut largest_at = 0.0;
    for step in 1..=40 {
        let z = a * step as f64 * 0.05;
        let plane = stress.plane(z).unwrap();
        let (sigma_r, sigma_z) = hertz_axis(z, a, nu);
        assert!((plane.zz[[c, c]] / p0 - sigma_z).abs() < 0.02, "sigma_z at z = {z}: {}", plane.zz[[c, c]] / p0);
        assert!((plane.xx[[c, c]] / p0 - sigma_r).abs() < 0.02, "sigma_r at z = {z}: {}", plane.xx[[c, c]] / p0);
        assert!((plane.yy[[c, c]] / p0 - sigma_r).abs() < 0.02, "sigma_r at z = {z}");
        let shear = plane.max_shear()[[c, c]] / p0;
        let vm = plane.von_mises()[[c, c]] / p0;
        // On the axis the stress is axisymmetric: von Mises is twice the
        // largest shear.
        assert!((vm - 2.0 * shear).abs() < 1e-3, "{vm} against {shear}");
        if shear > largest_shear {
            largest_shear = shear;
            largest_at = z / a;
        }
    }
    // Johnson: the largest shear, 0.31 p0, at 0.48 a for nu = 0.3.
    let (exact, exact_at) = (1..=10000)
        .map(|k| {
            let s = k as f64 * 1e-4 * 2.0;
            let (r, z) = hertz_axis(s * a, a, nu);
            (0.5 * (r - z), s)
        })
        .fold((0.0, 0.0), |m, v| if v.0 > m.0 { v } else { m });
    assert!((exact - 0.31).abs() < 0.005 && (exact_at - 0.48).abs() < 0.01, "{exact} at {exact_at}");
    assert!((largest_shear - exact).abs() < 0.02 * exact, "{largest_shear} against {exact}");
    assert!((largest_at - exact_at).abs() <= 0.05, "{largest_at} against {exact_at}");
}

#[test]
fn a_small_contact_in_a_large_domain_has_the_same_stresses_periodic_or_not() {
    // a = 8 cells in 256: the periodic images and the mean pressure change
    // the stresses by less than 1 % of p0.
    let (n, a, p0, nu) = (256, 8.0, 1e9, 0.3);
    let p = hertz(n, a, p0);
    let g = grid(n, n, 1.0);
    let mut periodic = HalfSpaceStress::new(p.view(), g, Boundary::Periodic, nu).unwrap();
    let mut free = HalfSpaceStress::new(p.view(), g, Boundary::NonPeriodic, nu).unwrap();
    for z in [0.3 * a, a, 3.0 * a] {
        let (ps, fs) = (periodic.plane(z).unwrap(), free.plane(z).unwrap());
        for (x, y) in
            [(&ps.xx, &fs.xx), (&ps.yy, &fs.yy), (&ps.zz, &fs.zz), (&ps.xz, &fs.xz), (&ps.yz, &fs.yz), (&ps.xy, &fs.xy)]
        {
            let worst = x.iter().zip(y).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(worst < 0.01 * p0, "at z = {z}: {}", worst / p0);
        }
    }
}

#[test]
fn principal_stresses_and_von_mises_of_known_states() {
    // Uniaxial: von Mises is the stress; pure shear: sqrt 3 tau and +-tau.
    let uni = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -5.0]];
    assert!((von_mises(&uni) - 5.0).abs() < 1e-12);
    assert_eq!(principal(&uni).map(|v| (v * 1e9).round() / 1e9), [0.0, 0.0, -5.0]);
    let shear = [[0.0, 2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
    assert!((von_mises(&shear) - 2.0 * 3f64.sqrt()).abs() < 1e-12);
    let s = principal(&shear);
    assert!((s[0] - 2.0).abs() < 1e-12 && s[1].abs() < 1e-12 && (s[2] + 2.0).abs() < 1e-12, "{s:?}");
    // A general tensor: the principal stresses keep its trace and its
    // invariant sum of squares.
    let t = [[3.0, 1.0, -0.5], [1.0, -2.0, 0.7], [-0.5, 0.7, 1.0]];
    let s = principal(&t);
    assert!(s[0] >= s[1] && s[1] >= s[2]);
    assert!((s.iter().sum::<f64>() - 2.0).abs() < 1e-12);
    let squares: f64 = t.iter().flatten().map(|v| v * v).sum();
    assert!((s.iter().map(|v| v * v).sum::<f64>() - squares).abs() < 1e-10);
}

#[test]
fn the_summary_finds_the_largest_von_mises_stress_and_counts_the_yielded_points() {
    let (n, a, p0, nu) = (65, 12.0, 1e9, 0.3);
    let p = hertz(n, a, p0);
    let g = grid(n, n, 1.0);
    let mut stress = HalfSpaceStress::new(p.view(), g, Boundary::NonPeriodic, nu).unwrap();
    let mut summary = StressSummary::new(Some(0.5 * p0));
    let (mut above, mut shear) = (0, 0.0f64);
    for z in [0.25 * a, 0.5 * a, a] {
        let plane = stress.plane(z).unwrap();
        let vm = plane.von_mises();
        summary.add(g, &plane, &vm);
        above += vm.iter().filter(|&&v| v > 0.5 * p0).count();
        shear = plane.max_shear().iter().fold(shear, |m, &t| m.max(t));
    }
    assert_eq!(summary.points, 3 * n * n);
    assert_eq!(summary.max_depth, 0.5 * a);
    assert_eq!(summary.max_at, (32.0, 32.0));
    // On the axis von Mises is |sigma_r - sigma_z| (Johnson eq. 3.45): at
    // 0.5 a within 2 % at 24 cells across.
    let (sigma_r, sigma_z) = hertz_axis(0.5 * a, a, nu);
    assert!((summary.max_von_mises / (p0 * (sigma_r - sigma_z).abs()) - 1.0).abs() < 0.02, "{summary:?}");
    // The count and the largest shear are those of the planes themselves
    // (the shear found without the principal stresses of every node).
    assert_eq!(summary.yielded_points, above);
    assert!(above > 0);
    assert_eq!(summary.max_shear, shear);
    // Hertz: the largest shear is about half the largest von Mises stress.
    assert!((summary.max_shear / summary.max_von_mises - 0.5).abs() < 0.05, "{summary:?}");
    assert_eq!(StressSummary { yield_strength: None, ..summary }.yielded_fraction(), None);
}

#[test]
fn bad_numbers_are_refused_with_what_is_wrong() {
    let p = Array2::zeros((4, 4));
    let g = grid(4, 4, 1e-6);
    assert_eq!(HalfSpaceStress::new(p.view(), g, Boundary::Periodic, 0.7).err(), Some(StressError::PoissonRatio(0.7)));
    assert!(matches!(
        HalfSpaceStress::new(p.view(), grid(5, 4, 1e-6), Boundary::Periodic, 0.3),
        Err(StressError::ShapeMismatch { .. })
    ));
    let mut s = HalfSpaceStress::new(p.view(), g, Boundary::Periodic, 0.3).unwrap();
    assert_eq!(s.plane(0.0).err(), Some(StressError::Depth(0.0)));
    // Deeper than a thousand scans (of 4 um here): refused, not NaN.
    assert_eq!(s.plane(1e300).err(), Some(StressError::TooDeep { depth: 1e300, side: 4e-6 }));
    assert!(s.plane(4e-3).is_ok());
    assert!(check_request(&Depths::Given(vec![1e-6, 5e-3]), g).is_err());
    assert!(check_request(&Depths::Given(vec![1e-6, 3e-3]), g).is_ok() && check_request(&Depths::Auto, g).is_ok());
    let line = Array2::zeros((1, 8));
    assert_eq!(
        HalfSpaceStress::new(line.view(), grid(8, 1, 1e-6), Boundary::Periodic, 0.3).err(),
        Some(StressError::Profile)
    );
    let mut bad = p.clone();
    bad[[1, 2]] = f64::NAN;
    assert!(matches!(
        HalfSpaceStress::new(bad.view(), g, Boundary::Periodic, 0.3),
        Err(StressError::NonFinitePressure { row: 1, col: 2, .. })
    ));
}

#[test]
fn the_largest_patch_counts_connected_contact_nodes_across_periodic_edges() {
    let mut p = Array2::zeros((6, 8));
    for (i, j) in [(0, 0), (0, 1), (5, 0), (3, 3), (3, 4), (4, 4), (2, 7)] {
        p[[i, j]] = 1.0;
    }
    // Non-periodic: {(3,3), (3,4), (4,4)} is the largest, and (0,7) added
    // stays alone; periodic, (0,0) joins (5,0) across the bottom edge and
    // (0,7) across the right one: four nodes.
    assert_eq!(largest_patch(&p, Boundary::NonPeriodic), 3);
    p[[0, 7]] = 1.0;
    assert_eq!(largest_patch(&p, Boundary::NonPeriodic), 3);
    assert_eq!(largest_patch(&p, Boundary::Periodic), 4);
}

#[test]
fn auto_depths_scale_with_the_largest_patch() {
    let (n, a) = (64, 10.0);
    let p = hertz(n, a, 1e9);
    // The patch is the Hertz disc of radius a: its depths are those
    // fractions of a, to what its nodes strictly inside r = a stand for
    // (305 nodes for pi a^2 = 314: 1.5 % in radius at a = 10 nodes).
    let depths = Depths::Auto.for_pressure(&p, grid(n, n, 1.0), Boundary::NonPeriodic);
    assert_eq!(depths.len(), AUTO_DEPTHS.len());
    for (d, f) in depths.iter().zip(AUTO_DEPTHS) {
        assert!((d / (f * a) - 1.0).abs() < 0.02, "{d} against {}", f * a);
    }
}

#[test]
fn a_section_is_the_row_of_each_plane() {
    let (n, a, p0, nu) = (48, 8.0, 1e9, 0.3);
    let p = hertz(n, a, p0);
    let mut stress = HalfSpaceStress::new(p.view(), grid(n, n, 1.0), Boundary::NonPeriodic, nu).unwrap();
    let depths = [2.0, 4.0, 8.0];
    let section = stress.section(24, &depths).unwrap();
    assert_eq!(section.von_mises.dim(), (3, n));
    for (k, &z) in depths.iter().enumerate() {
        let vm = stress.plane(z).unwrap().von_mises();
        assert_eq!(section.von_mises.row(k), vm.row(24));
    }
}
