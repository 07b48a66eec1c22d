//! Fuzzing that stays, on stable Rust: mutation fuzzing of the four parsers that read files a user
//! (or an attacker) hands to liquidsim, run by plain `cargo test --test it fuzz`.
//!
//! Targets: `scene` ([`liquidsim::scene::load`]: parse, validate, compile; never render), `sweep`
//! ([`Sweep::load`] and the expansion of its first and last sample), `gltf`
//! ([`liquidsim::geometry::gltf::import`], GLB and `.gltf`) and `pattern_png`
//! ([`Pattern::from_png`], the `[sensor] pattern_png` loader).
//!
//! - `LIQUIDSIM_FUZZ_SECONDS`: seconds per target (default 2, so `cargo test` stays quick; CI
//!   sets 30). `LIQUIDSIM_FUZZ_SEED`: the seed (default 1); the sequence of inputs is a function
//!   of the seed alone, so a run with more seconds replays a shorter one and goes on.
//! - Seeds: `scenes/*.toml`, `scenes/sweeps/*.toml`, `assets/containers/*.glb` and
//!   `tests/fuzz/corpus/<target>/`, each run unmutated first.
//! - Each input runs under `catch_unwind`; a panic fails the target with the input saved under
//!   `$CARGO_TARGET_TMPDIR/fuzz/` and its path printed. Copy it to
//!   `tests/fuzz/regressions/<target>/` once fixed: [`regressions_replay`] runs every file there.
//! - A single allocation over [`MAX_ALLOC_BYTES`] is refused by this binary's allocator, which
//!   first prints the path of the input being run (written to disk before each run); the process
//!   then aborts ("memory allocation of N bytes failed"). Parsers must refuse such sizes first.
//!
//! The mutator is written here on a seeded splitmix64 rather than taken from a crate: `arbitrary`
//! and `proptest` generate typed values from their own strategies, but neither mutates a corpus of
//! files, and what finds bugs here is structure-aware: replacing TOML/JSON numbers with boundary
//! values (0, −1, 1e-45, 3.4e38, NaN, 2³²), growing fixed-size arrays, deleting or duplicating
//! lines, re-framing GLB chunks with consistent lengths and PNG chunks with valid CRCs (crc32fast,
//! already a dependency of `png`), plus plain byte flips and truncation.

use liquidsim::dataset::sweep::Sweep;
use liquidsim::geometry::gltf;
use liquidsim::scene::{self, Overrides};
use liquidsim::sensor::projector::Pattern;
use std::alloc::{GlobalAlloc, Layout, System};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};
use std::time::{Duration, Instant};

/// Largest single allocation a parser may make while fuzzed, bytes: 1 GiB, 16 times the largest
/// legitimate buffer (a 4M-triangle mesh's 48-byte triangles, 192 MiB, is the nearest).
pub const MAX_ALLOC_BYTES: usize = 1 << 30;

/// The system allocator, refusing single allocations above [`MAX_ALLOC_BYTES`].
struct CappedAlloc;

/// Path of the input being run (printed by the allocator before it refuses).
static CURRENT_INPUT: Mutex<Option<PathBuf>> = Mutex::new(None);
/// Set while the allocator reports, so that its own printing cannot recurse into a report.
static REPORTING: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for CappedAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOC_BYTES {
            refuse(layout.size());
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if layout.size() > MAX_ALLOC_BYTES {
            refuse(layout.size());
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size > MAX_ALLOC_BYTES {
            refuse(new_size);
            return std::ptr::null_mut();
        }
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Prints which input asked for `size` bytes (the abort that follows names no input).
fn refuse(size: usize) {
    if REPORTING.swap(true, Ordering::SeqCst) {
        return;
    }
    if let Ok(current) = CURRENT_INPUT.try_lock() {
        let shown = current.as_deref().unwrap_or(Path::new("(none)"));
        eprintln!(
            "fuzz: an allocation of {size} bytes (over the {MAX_ALLOC_BYTES}-byte limit) was refused; the input is {}",
            shown.display()
        );
    }
    REPORTING.store(false, Ordering::SeqCst);
}

#[global_allocator]
static ALLOC: CappedAlloc = CappedAlloc;

/// A splitmix64 generator: the only source of randomness, so a seed fixes every input.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n (n > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
}

/// FNV-1a, for seeds per target and names of saved inputs.
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x100_0000_01b3)
    })
}

/// Boundary values that broke parsers before: tiny, huge, negative, non-finite, integer limits.
const INTERESTING: [&str; 22] = [
    "0",
    "-0.0",
    "-1",
    "1",
    "2",
    "1e-45",
    "1e-6",
    "0.01",
    "1e6",
    "1e7",
    "3.4e38",
    "1e308",
    "nan",
    "inf",
    "-inf",
    "255",
    "65536",
    "4294967295",
    "4000000000",
    "9223372036854775807",
    "-9223372036854775808",
    "0.5",
];

/// Byte ranges of the numbers in `text` (a digit run with sign, point and exponent).
fn numbers(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit()
            || (matches!(text[i], b'-' | b'+') && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        let inside_word = i > 0 && (text[i - 1].is_ascii_alphanumeric() || text[i - 1] == b'_');
        if starts && !inside_word {
            let start = i;
            i += 1;
            while i < text.len()
                && (text[i].is_ascii_digit()
                    || matches!(text[i], b'.' | b'e' | b'E' | b'_')
                    || (matches!(text[i], b'-' | b'+') && matches!(text[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Line ranges (without the newline) of `text`.
fn lines(text: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, b) in text.iter().enumerate() {
        if *b == b'\n' {
            out.push((start, i));
            start = i + 1;
        }
    }
    if start < text.len() {
        out.push((start, text.len()));
    }
    out
}

/// `text` with `range` replaced by `with`.
fn splice(text: &[u8], (a, b): (usize, usize), with: &[u8]) -> Vec<u8> {
    [&text[..a], with, &text[b..]].concat()
}

/// One structure-aware mutation of TOML or JSON text; `donors` supply spliced lines.
fn mutate_text(text: &[u8], rng: &mut Rng, donors: &[Vec<u8>]) -> Vec<u8> {
    match rng.below(10) {
        0..=3 => {
            let nums = numbers(text);
            if nums.is_empty() {
                return mutate_bytes(text, rng);
            }
            let at = *rng.pick(&nums);
            splice(text, at, rng.pick(&INTERESTING).as_bytes())
        }
        4 => {
            // Grow a fixed-size array: `[a, b]` becomes `[a, b, 99]`.
            let closes: Vec<usize> = (0..text.len()).filter(|&i| text[i] == b']').collect();
            if closes.is_empty() {
                return mutate_bytes(text, rng);
            }
            let at = *rng.pick(&closes);
            splice(text, (at, at), b", 99")
        }
        5 => {
            let ls = lines(text);
            if ls.is_empty() {
                return mutate_bytes(text, rng);
            }
            splice(text, *rng.pick(&ls), b"")
        }
        6 => {
            let ls = lines(text);
            if ls.is_empty() {
                return mutate_bytes(text, rng);
            }
            let (a, b) = *rng.pick(&ls);
            let line = [&text[a..b], b"\n"].concat();
            splice(text, (a, a), &line)
        }
        7 => {
            // A line from another seed, at a random line start.
            let donor = rng.pick(donors);
            let dl = lines(donor);
            let ls = lines(text);
            if dl.is_empty() || ls.is_empty() {
                return mutate_bytes(text, rng);
            }
            let (a, b) = *rng.pick(&dl);
            let line = [&donor[a..b], b"\n"].concat();
            let at = rng.pick(&ls).0;
            splice(text, (at, at), &line)
        }
        _ => mutate_bytes(text, rng),
    }
}

/// Tokens that change the meaning of text when inserted.
const TOKENS: [&[u8]; 12] = [
    b"\0", b"\"", b"[", b"]", b"{", b"}", b"=", b",", b"\n", b"[[", b"\xff", b"'''",
];

/// One byte-level mutation: flip, overwrite, insert a token, delete a run, or truncate.
fn mutate_bytes(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut out = data.to_vec();
    if out.is_empty() {
        let t: &[u8] = rng.pick::<&[u8]>(&TOKENS);
        out.extend_from_slice(t);
        return out;
    }
    let i = rng.below(out.len());
    match rng.below(5) {
        0 => out[i] ^= 1 << rng.below(8),
        1 => out[i] = rng.next() as u8,
        2 => {
            let t: &[u8] = rng.pick::<&[u8]>(&TOKENS);
            out.splice(i..i, t.iter().copied());
        }
        3 => {
            let n = (1 + rng.below(16)).min(out.len() - i);
            out.drain(i..i + n);
        }
        _ => out.truncate(i),
    }
    out
}

/// One mutation of a GLB: its JSON chunk mutated as text and the file re-framed with consistent
/// lengths (so the mutation reaches the JSON parser), or the raw bytes mutated (the framing).
fn mutate_glb(data: &[u8], rng: &mut Rng, donors: &[Vec<u8>]) -> Vec<u8> {
    let json_len = data
        .get(12..16)
        .map(|b| u32::from_le_bytes(b.try_into().unwrap()) as usize);
    match json_len {
        Some(n) if data.starts_with(b"glTF") && data.len() >= 20 + n && rng.below(4) != 0 => {
            let json = mutate_text(&data[20..20 + n], rng, donors);
            let rest = &data[20 + n..];
            let mut json = json;
            while !json.len().is_multiple_of(4) {
                json.push(b' ');
            }
            let total = (20 + json.len() + rest.len()) as u32;
            let mut out = Vec::with_capacity(total as usize);
            out.extend_from_slice(b"glTF");
            out.extend_from_slice(&2u32.to_le_bytes());
            out.extend_from_slice(&total.to_le_bytes());
            out.extend_from_slice(&(json.len() as u32).to_le_bytes());
            out.extend_from_slice(b"JSON");
            out.extend_from_slice(&json);
            out.extend_from_slice(rest);
            out
        }
        _ if data.starts_with(b"glTF") => {
            let mut out = data.to_vec();
            // Corrupt a length or a header word more often than random bytes.
            if rng.below(2) == 0 && out.len() >= 24 {
                let at = *rng.pick(&[4usize, 8, 12, 20 + json_len.unwrap_or(0)]);
                if at + 4 <= out.len() {
                    let v = *rng.pick(&[0u32, 1, 3, 0x7fff_ffff, u32::MAX, out.len() as u32]);
                    out[at..at + 4].copy_from_slice(&v.to_le_bytes());
                }
                out
            } else {
                mutate_bytes(&out, rng)
            }
        }
        _ => mutate_text(data, rng, donors),
    }
}

/// PNG chunks of `data` as (start of the length field, type, data range), if it parses.
fn png_chunks(data: &[u8]) -> Vec<(usize, [u8; 4], (usize, usize))> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 12 <= data.len() {
        let len = u32::from_be_bytes(data[at..at + 4].try_into().unwrap()) as usize;
        let kind: [u8; 4] = data[at + 4..at + 8].try_into().unwrap();
        let end = at + 8 + len;
        if end + 4 > data.len() {
            break;
        }
        out.push((at, kind, (at + 8, end)));
        at = end + 4;
    }
    out
}

/// One mutation of a PNG: a chunk's data changed and its CRC fixed (the header's width, height,
/// bit depth or colour type most often, so the decoder believes it), or raw bytes mutated.
fn mutate_png(data: &[u8], rng: &mut Rng) -> Vec<u8> {
    let chunks = png_chunks(data);
    if chunks.is_empty() || rng.below(3) == 0 {
        return mutate_bytes(data, rng);
    }
    let ihdr = chunks.iter().find(|c| &c.1 == b"IHDR").copied();
    let (at, kind, (a, b)) = match ihdr {
        Some(c) if rng.below(2) == 0 => c,
        _ => *rng.pick(&chunks),
    };
    let mut body = data[a..b].to_vec();
    if &kind == b"IHDR" && body.len() == 13 {
        match rng.below(4) {
            0 | 1 => {
                let field = rng.below(2) * 4;
                let v = *rng.pick(&[0u32, 1, 2, 639, 640, 65535, 100_000, 0x7fff_ffff]);
                body[field..field + 4].copy_from_slice(&v.to_be_bytes());
            }
            2 => body[8] = *rng.pick(&[1u8, 2, 4, 8, 16, 3, 0]),
            _ => body[9] = *rng.pick(&[0u8, 2, 3, 4, 6, 1]),
        }
    } else {
        body = mutate_bytes(&body, rng);
    }
    let mut out = data[..at].to_vec();
    out.extend_from_slice(&(body.len() as u32).to_be_bytes());
    out.extend_from_slice(&kind);
    out.extend_from_slice(&body);
    let mut crc = crc32fast::Hasher::new();
    crc.update(&kind);
    crc.update(&body);
    out.extend_from_slice(&crc.finalize().to_be_bytes());
    out.extend_from_slice(&data[b + 4..]);
    out
}

/// A mutator: (input, generator, donor seeds) to a new input.
type Mutator = fn(&[u8], &mut Rng, &[Vec<u8>]) -> Vec<u8>;

/// A target's runner: loads the input file and drops the result (errors are fine, panics not).
type Runner = fn(&Path);

/// A fuzz target: its seeds, how to mutate its inputs, and how to run one input file.
struct Target {
    name: &'static str,
    /// File name an input is written to before it runs (the extension selects the format).
    file: &'static str,
    seeds: Vec<Vec<u8>>,
    mutate: Mutator,
    run: Runner,
    /// Run every seed unmutated first (off for scenes: the shipped ones are tested elsewhere and
    /// compiling all ten takes about the default budget).
    seeds_first: bool,
}

fn run_scene(path: &Path) {
    let _ = scene::load(path, &Overrides::default());
}

fn run_sweep(path: &Path) {
    if let Ok(sweep) = Sweep::load(path) {
        let n = sweep.len();
        for i in [0, n.saturating_sub(1)] {
            if i < n {
                let spec = sweep.sample(i);
                let _ = sweep.scene_text(&spec);
            }
        }
    }
}

fn run_gltf(path: &Path) {
    let _ = gltf::import(path, &gltf::ImportOptions::default());
}

fn run_png(path: &Path) {
    // The default Kinect field (4:3) and a 64-pixel IR image.
    let _ = Pattern::from_png(path, [0.5, 0.375], 64);
}

fn text_mutator(data: &[u8], rng: &mut Rng, donors: &[Vec<u8>]) -> Vec<u8> {
    mutate_text(data, rng, donors)
}

fn glb_mutator(data: &[u8], rng: &mut Rng, donors: &[Vec<u8>]) -> Vec<u8> {
    mutate_glb(data, rng, donors)
}

fn png_mutator(data: &[u8], rng: &mut Rng, _: &[Vec<u8>]) -> Vec<u8> {
    mutate_png(data, rng)
}

/// Every file with extension `ext` in `dir` (sorted: the order is part of the seed).
fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    out.retain(|p| p.is_file() && p.extension().is_some_and(|e| e == ext));
    out.sort();
    out
}

/// The seed corpus of `target`: shipped files plus `tests/fuzz/corpus/<target>/`.
fn seeds(target: &str, shipped: &[(&str, &str)]) -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut paths = Vec::new();
    for (dir, ext) in shipped {
        paths.extend(files(&root.join(dir), ext));
    }
    let corpus = root.join("tests/fuzz/corpus").join(target);
    if let Ok(d) = std::fs::read_dir(&corpus) {
        let mut extra: Vec<PathBuf> = d.filter_map(|e| e.ok().map(|e| e.path())).collect();
        extra.sort();
        paths.extend(extra.into_iter().filter(|p| p.is_file()));
    }
    let out: Vec<Vec<u8>> = paths.iter().filter_map(|p| std::fs::read(p).ok()).collect();
    assert!(!out.is_empty(), "no seeds for fuzz target {target}");
    out
}

/// Seconds per target from `LIQUIDSIM_FUZZ_SECONDS` (default 2).
fn budget() -> Duration {
    let s = std::env::var("LIQUIDSIM_FUZZ_SECONDS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .unwrap_or(2.0);
    Duration::from_secs_f64(s.min(86_400.0))
}

/// The seed from `LIQUIDSIM_FUZZ_SEED` (default 1).
fn fuzz_seed() -> u64 {
    std::env::var("LIQUIDSIM_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

thread_local! {
    /// Where the last panic on this thread happened (the hook keeps quiet while fuzzing).
    static LAST_PANIC: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

/// Where the last panic on any thread happened (a panic in a rayon worker is re-raised on the
/// caller's thread without its location).
static LAST_PANIC_ANY: Mutex<String> = Mutex::new(String::new());

/// Installs (once) a panic hook that records the location instead of printing.
fn quiet_panics() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        panic::set_hook(Box::new(|info| {
            let at = info
                .location()
                .map(|l| format!("{}:{}", l.file(), l.line()))
                .unwrap_or_default();
            if let Ok(mut any) = LAST_PANIC_ANY.lock() {
                any.clone_from(&at);
            }
            LAST_PANIC.with(|p| *p.borrow_mut() = at);
        }));
    });
}

/// The panic's message from its payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(non-string panic payload)".into())
}

/// Runs the input at `path`; on a panic returns "message at file:line".
fn run_one(run: Runner, path: &Path) -> Result<(), String> {
    quiet_panics();
    LAST_PANIC.with(|p| p.borrow_mut().clear());
    panic::catch_unwind(AssertUnwindSafe(|| run(path))).map_err(|payload| {
        let mut at = LAST_PANIC.with(|p| p.borrow().clone());
        if at.is_empty() {
            at = LAST_PANIC_ANY.lock().map(|a| a.clone()).unwrap_or_default();
        }
        format!("{} at {at}", panic_message(&*payload))
    })
}

/// Every (text seed, number in it, boundary value) triple, in an order shuffled by `rng`: one
/// field at a time set to each of [`INTERESTING`], the mutation that found most range bugs
/// (`size_m = 3.4e38`, `ir_fy_px = 1e-6`). About 2 700 for the scene seeds: a 60 s run covers
/// most of them.
fn point_mutations(seeds: &[Vec<u8>], rng: &mut Rng) -> Vec<(usize, (usize, usize), &'static str)> {
    let mut out = Vec::new();
    for (s, seed) in seeds.iter().enumerate() {
        if seed.starts_with(b"glTF") || std::str::from_utf8(seed).is_err() {
            continue;
        }
        for at in numbers(seed) {
            out.extend(INTERESTING.iter().map(|v| (s, at, *v)));
        }
    }
    for i in (1..out.len()).rev() {
        out.swap(i, rng.below(i + 1));
    }
    out
}

/// Fuzzes `t` for the budget; panics (failing the test) listing every crashing input saved.
fn fuzz(t: Target) {
    let work = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz");
    std::fs::create_dir_all(&work).unwrap();
    let dir = tempfile::tempdir_in(&work).unwrap();
    let input = dir.path().join(t.file);
    let seed = fuzz_seed();
    let mut rng = Rng(seed ^ fnv(t.name.as_bytes()));
    let (start, budget) = (Instant::now(), budget());
    let (mut runs, mut crashes) = (0u64, Vec::new());
    let mut slowest = (0.0f64, 0u64);
    let first = if t.seeds_first { t.seeds.len() } else { 0 };
    let mut points = point_mutations(&t.seeds, &mut rng).into_iter();
    while runs < first as u64 || start.elapsed() < budget {
        let unmutated = t.seeds.get(runs as usize).filter(|_| runs < first as u64);
        // Even inputs walk the single-number sweep, odd ones are random mutation chains.
        let point = if runs % 2 == 0 { points.next() } else { None };
        let data = match (unmutated, point) {
            (Some(seed), _) => seed.clone(),
            (None, Some((s, at, value))) => splice(&t.seeds[s], at, value.as_bytes()),
            (None, None) => {
                let mut data = rng.pick(&t.seeds).clone();
                for _ in 0..1 + rng.below(4) {
                    data = (t.mutate)(&data, &mut rng, &t.seeds);
                }
                data
            }
        };
        std::fs::write(&input, &data).unwrap();
        *CURRENT_INPUT.lock().unwrap() = Some(input.clone());
        let t0 = Instant::now();
        let result = run_one(t.run, &input);
        let took = t0.elapsed().as_secs_f64();
        if took > slowest.0 {
            slowest = (took, runs);
        }
        if let Err(why) = result {
            let ext = Path::new(t.file).extension().unwrap().to_string_lossy();
            let saved = work.join(format!("crash-{}-{:016x}.{ext}", t.name, fnv(&data)));
            std::fs::write(&saved, &data).unwrap();
            eprintln!(
                "fuzz {}: input {runs} panicked: {why}\n  saved: {}",
                t.name,
                saved.display()
            );
            crashes.push(saved);
            if crashes.len() >= 5 {
                break;
            }
        }
        runs += 1;
    }
    *CURRENT_INPUT.lock().unwrap() = None;
    println!(
        "fuzz {}: {runs} inputs in {:.1} s (seed {seed}, {} seeds), {} crashes; slowest input {:.2} s (#{})",
        t.name,
        start.elapsed().as_secs_f64(),
        t.seeds.len(),
        crashes.len(),
        slowest.0,
        slowest.1
    );
    assert!(
        crashes.is_empty(),
        "fuzz {}: {} inputs panicked, saved as {crashes:?}",
        t.name,
        crashes.len()
    );
}

#[test]
fn fuzz_scene() {
    fuzz(Target {
        name: "scene",
        file: "scene.toml",
        seeds: seeds("scene", &[("scenes", "toml")]),
        mutate: text_mutator,
        run: run_scene,
        seeds_first: false,
    });
}

#[test]
fn fuzz_sweep() {
    fuzz(Target {
        name: "sweep",
        file: "sweep.toml",
        seeds: seeds("sweep", &[("scenes/sweeps", "toml")]),
        mutate: text_mutator,
        run: run_sweep,
        seeds_first: true,
    });
}

#[test]
fn fuzz_gltf() {
    fuzz(Target {
        name: "gltf",
        file: "asset.glb",
        seeds: seeds("gltf", &[("assets/containers", "glb")]),
        mutate: glb_mutator,
        run: run_gltf,
        seeds_first: true,
    });
}

#[test]
fn fuzz_pattern_png() {
    fuzz(Target {
        name: "pattern_png",
        file: "pattern.png",
        seeds: seeds("pattern_png", &[]),
        mutate: png_mutator,
        run: run_png,
        seeds_first: true,
    });
}

/// Replays every saved input under `tests/fuzz/regressions/<target>/`: none may panic. A file
/// `NAME.expect` beside an input holds text its error must contain (checked for glTF and scene
/// inputs).
#[test]
fn regressions_replay() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz/regressions");
    let targets: [(&str, Runner); 4] = [
        ("scene", run_scene),
        ("sweep", run_sweep),
        ("gltf", run_gltf),
        ("pattern_png", run_png),
    ];
    let mut replayed = 0;
    let mut failures = Vec::new();
    for (name, run) in targets {
        let Ok(dir) = std::fs::read_dir(root.join(name)) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = dir.filter_map(|e| e.ok().map(|e| e.path())).collect();
        paths.retain(|p| p.extension().is_none_or(|e| e != "expect"));
        paths.sort();
        for path in paths {
            replayed += 1;
            if let Err(why) = run_one(run, &path) {
                failures.push(format!("{}: {why}", path.display()));
                continue;
            }
            let expect = path.with_extension("expect");
            if !expect.exists() {
                continue;
            }
            let want = std::fs::read_to_string(&expect).unwrap();
            let error = match name {
                "gltf" => gltf::import(&path, &gltf::ImportOptions::default())
                    .err()
                    .map(|e| e.to_string()),
                "scene" => scene::load(&path, &Overrides::default())
                    .err()
                    .map(|e| e.to_string()),
                _ => continue,
            };
            if !error.as_ref().is_some_and(|e| e.contains(want.trim())) {
                failures.push(format!(
                    "{}: expected an error containing {:?}, got {error:?}",
                    path.display(),
                    want.trim(),
                ));
            }
        }
    }
    println!("fuzz regressions: {replayed} inputs replayed");
    for f in &failures {
        println!("failed: {f}");
    }
    assert!(
        replayed > 0,
        "no regression inputs under {}",
        root.display()
    );
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The mutator is deterministic for a seed and changes its input.
#[test]
fn mutations_are_seeded_and_structure_aware() {
    let text = b"[camera]\nposition_m = [0, -0.3, 0.35]\nfx_px = 525.0\n".to_vec();
    let run = |seed| {
        let mut rng = Rng(seed);
        (0..50)
            .map(|_| mutate_text(&text, &mut rng, std::slice::from_ref(&text)))
            .collect::<Vec<_>>()
    };
    // Two generators on the same seed, each fresh: equal sequences; another seed: another one.
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    let changed = run(7).iter().filter(|m| **m != text).count();
    assert!(
        changed >= 45,
        "only {changed} of 50 mutations changed the input"
    );
    assert_eq!(numbers(&text), vec![(23, 24), (26, 30), (32, 36), (46, 51)]);
    // A mutated PNG header keeps a valid CRC, so the decoder reaches the new size.
    let png = tiny_png();
    let mut rng = Rng(3);
    let mutated = (0..40).map(|_| mutate_png(&png, &mut rng)).find(|m| {
        let c = png_chunks(m);
        c.first().is_some_and(|c| &c.1 == b"IHDR") && m[16..24] != png[16..24]
    });
    let m = mutated.expect("an IHDR size mutation in 40 tries");
    let (at, _, (a, b)) = png_chunks(&m)[0];
    let crc = crc32fast::hash(&m[at + 4..b]);
    assert_eq!(m[b..b + 4], crc.to_be_bytes(), "CRC of {:?}", &m[a..b]);
}

/// A 4x3 8-bit grey PNG.
fn tiny_png() -> Vec<u8> {
    let img = image::GrayImage::from_fn(4, 3, |x, y| image::Luma([(x * 60 + y * 7) as u8]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}
