//! Named scenarios of the paper, and the steady window each is judged over.

use trajectory::{Shape, TrajectoryConfig};

/// Length of one lap (circle) or one period along the path (sine), s; for other shapes
/// the last tenth of the run.
pub fn steady_window(trajectory: &TrajectoryConfig, duration: f64) -> f64 {
    let v = trajectory.speed;
    match &trajectory.shape {
        Shape::Circle { radius, .. } => 2.0 * std::f64::consts::PI * radius / v,
        Shape::Sine {
            amplitude,
            wavelength,
        } => {
            // One wavelength of arc at constant path speed.
            let k = 2.0 * std::f64::consts::PI / wavelength;
            let n = 4096;
            let h = wavelength / n as f64;
            let arc: f64 = (0..n)
                .map(|i| {
                    let x = (i as f64 + 0.5) * h;
                    (1.0 + (amplitude * k * (k * x).cos()).powi(2)).sqrt() * h
                })
                .sum();
            arc / v
        }
        _ => 0.1 * duration,
    }
}
