//! The observation layer on synthetic trajectories whose answers are known
//! (run with `cargo test --release`). Seeds are fixed, so each test is
//! deterministic; the tolerances are several standard errors of the
//! estimates, worked out in each test's comment.

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use tissue::observe::analysis::{brownian_tau_d, diffusion, tau_alpha};
use tissue::observe::dynamics::DynamicsAccumulator;
use tissue::observe::unwrap::Unwrapper;
use tissue_models::{PeriodicBox, Vec2};

fn normal(rng: &mut impl Rng) -> Vec2 {
    Vec2::new(rng.sample(StandardNormal), rng.sample(StandardNormal))
}

/// Free Brownian walkers (D = 0.05, b = 0.5) give tau_alpha D = c_B = 0.13626.
/// Tolerance 4%: tau_alpha = 2.7 comes from Q over 1000 walkers and ~70
/// independent origin windows (relative error < 0.5%, plus < 0.5% from
/// interpolating between lags 10 per decade); D from the MSD fit on
/// t in [10, 100] of a 200-long run: 1000 walkers x ~2-20 independent
/// windows give a relative standard error of about 1.5%.
#[test]
fn brownian_walkers_give_the_brownian_tau_alpha_d() {
    let (n, d, h) = (1000, 0.05, 0.1);
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let mut pos = vec![Vec2::zeros(); n];
    let mut acc = DynamicsAccumulator::new(h, 1000, 10, 10, 0.5);
    for _ in 0..=2000 {
        acc.add(&pos);
        for p in pos.iter_mut() {
            *p += (2.0 * d * h).sqrt() * normal(&mut rng);
        }
    }
    let c = acc.curves();
    let tau = tau_alpha(&c.lag, &c.overlap_com_removed).expect("Q crosses 1/e");
    let fit = diffusion(&c.lag, &c.msd_com_removed, &c.origins, 10).expect("diffusive tail");
    let product = tau * fit.diffusion;
    let cb = brownian_tau_d(0.5);
    assert!(
        (product / cb - 1.0).abs() < 0.04,
        "tau_alpha = {tau}, D = {}, product {product} vs {cb}",
        fit.diffusion
    );
    assert!(
        (fit.diffusion / d - 1.0).abs() < 0.04,
        "D = {}",
        fit.diffusion
    );
    assert!((fit.long_time_alpha - 1.0).abs() < 0.05 && !fit.subdiffusive);
}

/// Persistent random walkers (speed v0 = 0.1, rotational diffusion Dr = 1)
/// follow MSD = 2 v0^2 tp [t - tp (1 - exp(-t/tp))], tp = 1/Dr. Integrated
/// with steps of 0.002 (time-discretisation error ~0.1%), sampled every 0.05,
/// 2000 walkers over 60 tp. Tolerance 5% up to t = 10 tp: there the MSD
/// estimate averages 2000 walkers over ~6 independent windows, a relative
/// standard error near 1.3%; at short times it is far smaller.
#[test]
fn persistent_walkers_follow_the_analytic_msd() {
    let (n, v0, dr, h, sub) = (2000, 0.1, 1.0, 0.002, 25);
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let mut pos = vec![Vec2::zeros(); n];
    let mut theta: Vec<f64> = (0..n)
        .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
        .collect();
    let interval = h * sub as f64;
    let mut acc = DynamicsAccumulator::new(interval, 200, 10, 4, 0.5);
    for _ in 0..=1200 {
        acc.add(&pos);
        for _ in 0..sub {
            for (p, th) in pos.iter_mut().zip(theta.iter_mut()) {
                *p += v0 * h * Vec2::new(th.cos(), th.sin());
                *th += (2.0 * dr * h).sqrt() * rng.sample::<f64, _>(StandardNormal);
            }
        }
    }
    let c = acc.curves();
    let tp = 1.0 / dr;
    let mut compared = 0;
    for (t, m) in c.lag.iter().zip(&c.msd) {
        if *t > 10.0 * tp {
            break;
        }
        let exact = 2.0 * v0 * v0 * tp * (t - tp * (1.0 - (-t / tp).exp()));
        assert!(
            (m / exact - 1.0).abs() < 0.05,
            "t = {t}: MSD {m}, exact {exact}"
        );
        compared += 1;
    }
    assert!(compared >= 20);
}

/// Walkers in a small periodic box, seen only through wrapped positions and
/// unwrapped by minimum images, give the same MSD as the free walkers (to
/// rounding), even when the arrays come in a different order every sample.
#[test]
fn wrapped_walkers_give_the_unwrapped_msd() {
    let bx = PeriodicBox::new(5.0, 4.0);
    let n = 200;
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let mut free: Vec<Vec2> = (0..n)
        .map(|_| Vec2::new(rng.random_range(0.0..5.0), rng.random_range(0.0..4.0)))
        .collect();
    let tags: Vec<u64> = (0..n as u64).map(|t| 1000 + 7 * t).collect();
    let mut unwrap = Unwrapper::new(
        bx,
        &tags,
        &free.iter().map(|p| bx.wrap(*p)).collect::<Vec<_>>(),
    );
    let mut direct = DynamicsAccumulator::new(0.1, 300, 10, 5, 0.5);
    let mut through_box = DynamicsAccumulator::new(0.1, 300, 10, 5, 0.5);
    for s in 0..1000 {
        direct.add(&free);
        through_box.add(unwrap.positions());
        for p in free.iter_mut() {
            *p += 0.15 * normal(&mut rng) + Vec2::new(0.02, -0.01);
        }
        // Present the wrapped positions in a rotated order.
        let k = s % n;
        let order: Vec<usize> = (0..n).map(|i| (i + k) % n).collect();
        let t: Vec<u64> = order.iter().map(|&i| tags[i]).collect();
        let w: Vec<Vec2> = order.iter().map(|&i| bx.wrap(free[i])).collect();
        unwrap.update(&t, &w).unwrap();
    }
    let (a, b) = (direct.curves(), through_box.curves());
    let crossed = free
        .iter()
        .filter(|p| p.x.abs() > 5.0 || p.y.abs() > 4.0)
        .count();
    assert!(crossed > n / 2, "only {crossed} walkers left the box");
    for k in 0..a.lag.len() {
        assert!(
            (a.msd[k] - b.msd[k]).abs() < 1e-9 * a.msd[k],
            "lag {}",
            a.lag[k]
        );
        assert_eq!(a.overlap[k], b.overlap[k]);
    }
}
