//! One renderer cycle with every layer on (damping, passivity, saturation, slew).

use criterion::{Criterion, criterion_group, criterion_main};
use haptics::{GuidanceInput, GuidanceSettings, PassivitySettings, Renderer, nalgebra::Vector3};
use std::hint::black_box;

fn render(c: &mut Criterion) {
    let settings = GuidanceSettings {
        damping_n_s_per_m: 5.0,
        rotational_damping_n_m_s_per_rad: 0.01,
        passivity: Some(PassivitySettings::default()),
        ..GuidanceSettings::default()
    };
    let mut renderer = Renderer::new(settings).expect("valid settings");
    let mut k = 0u32;
    c.bench_function("haptics_render_all_layers", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let phase = f64::from(k % 1000) * 1e-3;
            let input = GuidanceInput {
                position_error_m: Vector3::new(0.01 * phase.sin(), 0.02, -0.01),
                rotation_error_rad: Vector3::new(0.0, 0.0, -0.05 * phase),
                velocity_m_per_s: Vector3::new(0.05 * phase.cos(), 0.0, 0.01),
                rotation_rate_rad_per_s: Vector3::new(0.0, 0.0, 0.1),
            };
            black_box(renderer.render(black_box(&input), 2.5e-4))
        });
    });
}

criterion_group!(benches, render);
criterion_main!(benches);
