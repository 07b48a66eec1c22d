//! `cargo bench`: every throughput figure of docs/performance.md, as `liquidsim bench` measures
//! them: closest-hit rays/s and the RGB frame on the mug scene; the Kinect frame (IR 1 spp with
//! block matching, and ideal mode) on the CPU and, with a hardware GPU, the GPU; dataset one's
//! samples/s with the stage profile and peak memory; the depth sequence's frames/s; one 700-frame
//! trial of paper 2's training sweep. `LIQUIDSIM_BENCH_QUICK=1` runs the first two only.
//! `benches/compare.sh OLD NEW` runs two binaries' `bench` commands alternately for ratios.

use liquidsim::bench;
use liquidsim::gpu::Backend;
use std::path::{Path, PathBuf};

fn path(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn run() -> anyhow::Result<()> {
    println!(
        "{}",
        bench::run(&path("scenes/mug_water.toml"), 640, 480, 16, 3)?
    );
    println!(
        "{}",
        bench::run_sensor(&path("scenes/kinect_mug_water.toml"), 3, Backend::Auto)?
    );
    if std::env::var_os("LIQUIDSIM_BENCH_QUICK").is_some() {
        return Ok(());
    }
    let one = path("scenes/sweeps/paper_fill_dataset_one.toml");
    println!("{}", bench::run_dataset(&one, 12, Backend::Cpu)?);
    let qvga = path("scenes/slosh_bench_qvga.toml");
    println!("{}", bench::run_sequence(&qvga, 500, Backend::Cpu)?);
    let train = path("scenes/sweeps/paper_viscosity_train.toml");
    println!("{}", bench::run_dataset(&train, 1, Backend::Cpu)?);
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
