//! Paper 2 §IV: the elevation maps e_t over C, the variance map v_t over the last n frames and
//! the scalar surface-motion signal σ\[t\].
//!
//! e_t\[x\] is the height above the table (mm) of pixel x's point when its horizontal projection
//! lies in C, and 0 otherwise (missing depth included). v_t\[x\] is the variance of e_t'\[x\] over
//! the window W = {t − n + 1, …, t} when none of them is 0, and −1 otherwise (so flickering points
//! never contribute extreme variances). σ\[t\] is the mean of the v_t\[x\] ≥ 0: the paper's text calls
//! it the "selective mean" while its formula prints a max; the mean is taken (a max over a few
//! thousand pixels would follow the noisiest one). The paper leaves n open: n = 10 frames (1/3 s
//! at 30 Hz, [`DEFAULT_WINDOW`]) is shorter than a period of the slowest fundamentals (≈ 2 Hz), so
//! σ keeps a ripple at twice the sloshing frequency (which the spectrum features see), but it
//! follows the decay of a shallow bowl, over within 10–20 frames, that 15 frames smeared out.

use super::recording::DepthSequence;
use super::surface::SurfaceRegion;
use rayon::prelude::*;

/// Default variance window n, frames (1/3 s). Paper 2 leaves n open. On the full training sweep
/// (`eval viscosity --window`, leave-one-out, trigger ρ = 0.5–0.9) n = 10 gave the fewest
/// errors: n = 8 came close, n = 15 made 16–19 NN and 14–27 regression-based errors of 357
/// where n = 10 made 7–13 and 4–16 (a shallow bowl's σ decays
/// within 10–20 frames, and a longer window smears that decay), and 5 left σ too noisy to
/// trigger on (27 of 360 sequences failed).
pub const DEFAULT_WINDOW: usize = 10;

/// The elevation map of one depth frame over C, millimetres (0 outside C or without depth).
pub fn elevation_map(depth: &[f32], seq: &DepthSequence, region: &SurfaceRegion) -> Vec<f32> {
    let cam = &seq.camera;
    let w = cam.width as usize;
    depth
        .iter()
        .enumerate()
        .map(|(i, &z)| {
            if z <= 0.0 {
                return 0.0;
            }
            let p = cam.unproject((i % w) as f32, (i / w) as f32) * z;
            if region.inside(p) {
                // A reading exactly at table height would alias "missing": keep it non-zero.
                (1e3 * region.height(p)).max(f32::MIN_POSITIVE)
            } else {
                0.0
            }
        })
        .collect()
}

/// The elevation maps of every frame of `seq` ([`elevation_map`]).
pub fn elevation_maps(seq: &DepthSequence, region: &SurfaceRegion) -> Vec<Vec<f32>> {
    seq.frames
        .par_iter()
        .map(|d| elevation_map(d, seq, region))
        .collect()
}

/// σ\[t\] for every frame t of `seq` (mm²); frames before the first full window read 0.
pub fn surface_signal(seq: &DepthSequence, region: &SurfaceRegion, window: usize) -> Vec<f64> {
    sigma_from_maps(&elevation_maps(seq, region), window)
}

/// A frame has lost its depth over the liquid when fewer than this share of frame 0's readings
/// in C remain. A sloshing opaque surface keeps nearly all of them (it tilts by a few degrees);
/// a dropped frame, a covered lens or a damaged file keeps none.
pub const MIN_REGION_COVERAGE: f64 = 0.5;

/// Refuses elevation maps of which any frame has lost its depth over C
/// ([`MIN_REGION_COVERAGE`]), naming the frames. No share of such frames is tolerated: one
/// frame without readings in C empties the variance window of the n frames that hold it (σ = 0
/// there, which the trigger reads as a still surface), so a few of them already move the crop.
pub fn check_region_coverage(maps: &[Vec<f32>]) -> anyhow::Result<()> {
    let counts: Vec<usize> = maps
        .par_iter()
        .map(|m| m.iter().filter(|e| **e != 0.0).count())
        .collect();
    let Some(&first) = counts.first() else {
        anyhow::bail!("the sequence has no frames");
    };
    let need = (MIN_REGION_COVERAGE * first as f64).ceil().max(1.0) as usize;
    let lost: Vec<usize> = (0..counts.len()).filter(|&t| counts[t] < need).collect();
    if lost.is_empty() {
        return Ok(());
    }
    // Runs of consecutive frames, "100–699", the first ten of them.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &t in &lost {
        match runs.last_mut() {
            Some(r) if r.1 + 1 == t => r.1 = t,
            _ => runs.push((t, t)),
        }
    }
    let mut list: Vec<String> = runs
        .iter()
        .take(10)
        .map(|&(a, b)| {
            if a == b {
                format!("{a}")
            } else {
                format!("{a}–{b}")
            }
        })
        .collect();
    if runs.len() > 10 {
        list.push("…".into());
    }
    anyhow::bail!(
        "{} of {} frames have no depth over the liquid (fewer than {:.0} % of frame 0's {first} readings in the region C): frames {}",
        lost.len(),
        counts.len(),
        100.0 * MIN_REGION_COVERAGE,
        list.join(", ")
    )
}

/// σ\[t\] from the elevation maps (see the module docs).
pub fn sigma_from_maps(maps: &[Vec<f32>], window: usize) -> Vec<f64> {
    let n = window.max(2);
    (0..maps.len())
        .into_par_iter()
        .map(|t| {
            if t + 1 < n {
                return 0.0;
            }
            let w = &maps[t + 1 - n..=t];
            let (mut sum, mut count) = (0.0f64, 0usize);
            for x in 0..maps[t].len() {
                if w.iter().any(|m| m[x] == 0.0) {
                    continue; // v_t[x] = −1
                }
                let mean = w.iter().map(|m| m[x] as f64).sum::<f64>() / n as f64;
                let var = w.iter().map(|m| (m[x] as f64 - mean).powi(2)).sum::<f64>() / n as f64;
                sum += var;
                count += 1;
            }
            if count == 0 {
                0.0
            } else {
                sum / count as f64
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_without_depth_over_the_liquid_are_named() {
        // 10 readings in C in frame 0; frames 3–5 and 8 keep 4 of them (under half), frame 6
        // keeps 5 (exactly half: enough).
        let map = |valid: usize| -> Vec<f32> {
            (0..12)
                .map(|i| if i < valid { 40.0 } else { 0.0 })
                .collect()
        };
        let keep = [10, 10, 10, 4, 4, 4, 5, 10, 4, 10];
        let maps: Vec<Vec<f32>> = keep.iter().map(|&k| map(k)).collect();
        let e = check_region_coverage(&maps).unwrap_err().to_string();
        assert!(
            e.contains("4 of 10 frames")
                && e.contains("frames 3–5, 8")
                && e.contains("10 readings"),
            "{e}"
        );
        assert!(check_region_coverage(&maps[..3]).is_ok());
        // Frame 0 without any reading in C.
        let e = check_region_coverage(&[map(0), map(3)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("frames 0"), "{e}");
    }

    #[test]
    fn sigma_is_the_mean_variance_of_the_pixels_seen_in_every_frame() {
        // Pixel 0 oscillates ±a (variance a² over a window of whole periods), pixel 1 is still,
        // pixel 2 drops out once (excluded), pixel 3 is outside C (always 0).
        let a = 2.0f32;
        let maps: Vec<Vec<f32>> = (0..8)
            .map(|t| {
                let s = if t % 2 == 0 { a } else { -a };
                vec![50.0 + s, 50.0, if t == 5 { 0.0 } else { 50.0 }, 0.0]
            })
            .collect();
        let sigma = sigma_from_maps(&maps, 4);
        assert_eq!(sigma[..3], [0.0, 0.0, 0.0]);
        // Windows ending at 3 and 4 include frame ≤ 4: pixels 0, 1, 2 count → (a² + 0 + 0) / 3.
        assert!((sigma[3] - (a * a) as f64 / 3.0).abs() < 1e-9);
        // Windows that hold frame 5 drop pixel 2: (a² + 0) / 2.
        for (t, s) in sigma.iter().enumerate().skip(5) {
            assert!((s - (a * a) as f64 / 2.0).abs() < 1e-9, "{t}");
        }
    }
}
