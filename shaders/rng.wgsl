// Mirrors src/rng.rs: the counter-based PCG hash stream keyed by (seed, frame, pixel, sample).

fn pcg_hash(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

struct SampleRng {
    state: u32,
}

fn rng_new(seed: u32, frame: u32, pixel: u32, sample: u32) -> SampleRng {
    return SampleRng(pcg_hash(seed ^ pcg_hash(frame ^ pcg_hash(pixel ^ pcg_hash(sample)))));
}

fn rng_next_u32(rng: ptr<function, SampleRng>) -> u32 {
    (*rng).state = pcg_hash((*rng).state);
    return (*rng).state;
}

// Uniform in [0, 1), 24 bits (exact in f32).
fn rng_next_f32(rng: ptr<function, SampleRng>) -> f32 {
    return f32(rng_next_u32(rng) >> 8u) * (1.0 / 16777216.0);
}

// Standard normal (Box–Muller), as SampleRng::next_gaussian.
fn rng_next_gaussian(rng: ptr<function, SampleRng>) -> f32 {
    let u1 = 1.0 - rng_next_f32(rng);
    let u2 = rng_next_f32(rng);
    return sqrt(-2.0 * log(u1)) * cos(TAU * u2);
}

// The noise streams' sample ids (STREAM_IR_NOISE, STREAM_RGB_NOISE) are rng::stream's, through the
// generated prelude.
