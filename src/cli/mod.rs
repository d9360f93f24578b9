//! The `specula` command line: its arguments, the `render`, `info` and `media` commands, and the
//! lab of `bench` and `experiment` (kept out of the library).
//!
//! Exit codes: 0 success; 1 an error in the input, the output or the render (one line on
//! stderr, no output file written); 2 a malformed command line; 130 interrupted by a signal —
//! SIGINT (Ctrl-C), SIGTERM (`timeout`, batch schedulers) or SIGHUP, all handled alike. During a
//! render the first signal stops it within a bounce wave and the partial image is written and
//! said to be partial; a second signal, or a first one outside a render, aborts at once:
//! nothing more is written and every temporary file in flight is removed.

mod bench;
mod chart;
mod experiment;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use specula::accel::{Accel, Backend};
use specula::film::{self, PngOptions};
use specula::integrator::{self, RenderControl};
use specula::scene::Scene;
use specula::stats::RenderStats;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "specula",
    version,
    about = "A physically based renderer: Embree or a pure-Rust BVH for traversal, Fresnel optics and MPML media in Rust"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file (or the built-in default scene) to a PNG or EXR image.
    Render(RenderArgs),
    /// Print the specula version, the Embree version in use and the available backends.
    Info,
    /// List the media and interfaces of an MPML file (specula's built-in library when absent):
    /// colour type, wavelength range, n and σa at 450/550/650 nm, scattering.
    Media {
        /// MPML file.
        file: Option<PathBuf>,
    },
    /// Measure traversal throughput (Mrays/s) of every backend on a mesh: a table and a chart.
    Bench(bench::BenchArgs),
    /// Reproduce the course's experiments.
    Experiment {
        #[command(subcommand)]
        experiment: ExperimentCommand,
    },
}

#[derive(Subcommand)]
enum ExperimentCommand {
    /// Russian roulette vs splitting by efficiency on the golden bunny and the glass elephant:
    /// writes DIR/roulette.md (tables), DIR/roulette.png (chart) and DIR/roulette.json, and
    /// caches the reference renders in DIR.
    Roulette {
        /// A small version (64×64, seconds).
        #[arg(long)]
        quick: bool,
        /// Output folder (created if missing).
        #[arg(short, long, value_name = "DIR", default_value = "experiment-results")]
        output: PathBuf,
    },
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Scene file (TOML); the built-in default scene when absent.
    scene: Option<PathBuf>,
    /// Output image (.png or .exr). Default: the scene's `film.output`, else `specula.png`.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Samples per pixel.
    #[arg(long)]
    spp: Option<u32>,
    /// Image size as WIDTHxHEIGHT, e.g. 512x512.
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Traversal backend.
    #[arg(long, value_parser = named(&Backend::ALL, Backend::name))]
    accel: Option<Backend>,
    /// Render threads (default: all cores; at most 16 per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Random seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Maximum path depth.
    #[arg(long)]
    max_depth: Option<u32>,
    /// Bounces on which both reflection and transmission are followed.
    #[arg(long)]
    split: Option<u32>,
    /// Russian roulette after the split bounces.
    #[arg(long, value_parser = parse_on_off)]
    roulette: Option<bool>,
    /// Spectral rendering (four wavelengths per path; the default).
    #[arg(long, conflicts_with = "rgb")]
    spectral: bool,
    /// RGB rendering at 700/550/425 nm, as the course framework did (faster, no dispersion).
    #[arg(long)]
    rgb: bool,
    /// PNG exposure in stops.
    #[arg(long)]
    exposure: Option<f32>,
    /// Also write the per-pixel, per-channel variance of the pixel values (s²/n) as an EXR.
    #[arg(long, value_name = "FILE.exr")]
    variance: Option<PathBuf>,
    /// Write the render statistics as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    stats: Option<PathBuf>,
    /// No progress bar and no summary line.
    #[arg(short, long)]
    quiet: bool,
}

fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or("expected WIDTHxHEIGHT, e.g. 512x512")?;
    let w = w
        .trim()
        .parse::<u32>()
        .map_err(|_| format!("bad width '{w}'"))?;
    let h = h
        .trim()
        .parse::<u32>()
        .map_err(|_| format!("bad height '{h}'"))?;
    if w == 0 || h == 0 {
        return Err("width and height must be at least 1".into());
    }
    Ok((w, h))
}

fn parse_on_off(s: &str) -> std::result::Result<bool, String> {
    match s {
        "on" | "true" | "yes" => Ok(true),
        "off" | "false" | "no" => Ok(false),
        _ => Err(format!("expected on or off, found '{s}'")),
    }
}

/// Exit status of an interrupted run (128 + SIGINT's number, whichever signal it was: the
/// handler is not told which).
const EXIT_INTERRUPTED: i32 = 130;

/// Set by the first signal; a render's cancel flag.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// What the first signal does ([`install_signal_handler`]): [`ABORT`], [`STOP_RENDER`] or
/// [`FINISH_WRITING`].
static ON_FIRST_SIGNAL: AtomicU8 = AtomicU8::new(ABORT);
/// Remove the temporary files in flight and exit.
const ABORT: u8 = 0;
/// Stop the render (it writes its partial image).
const STOP_RENDER: u8 = 1;
/// Let the outputs being written be finished.
const FINISH_WRITING: u8 = 2;

/// Handles SIGINT, SIGTERM and SIGHUP (the `ctrlc` crate's `termination` feature), on a thread
/// of its own: the first signal does what [`ON_FIRST_SIGNAL`] says, a second one aborts. An
/// abort removes every temporary output file in flight before it exits
/// ([`film::output::abandon_writes`]), so no signal leaves one behind.
fn install_signal_handler() {
    let _ = ctrlc::set_handler(|| {
        let again = INTERRUPTED.swap(true, Ordering::SeqCst);
        match ON_FIRST_SIGNAL.load(Ordering::SeqCst) {
            STOP_RENDER if !again => eprintln!(
                "\nspecula: interrupted: stopping the render to write what is done (Ctrl-C again aborts)"
            ),
            FINISH_WRITING if !again => eprintln!(
                "\nspecula: interrupted: finishing the output files (Ctrl-C again aborts)"
            ),
            _ => {
                film::output::abandon_writes();
                let again = if again { " again" } else { "" };
                eprintln!("\nspecula: interrupted{again}: aborting without output");
                std::process::exit(EXIT_INTERRUPTED);
            }
        }
    });
}

/// Runs the command line and exits with its status.
pub fn main() {
    let cli = Cli::try_parse().unwrap_or_else(|e| usage_error(e));
    install_signal_handler();
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Info => info(),
        Command::Media { file } => media(file.as_deref()),
        Command::Bench(args) => bench(&args),
        Command::Experiment { experiment } => run_experiment(experiment),
    };
    if let Err(e) = result {
        // One line: the context chain joined, without causes the message already ends with
        // (an I/O error names its cause in its own message).
        let mut msg = String::new();
        for cause in e.chain().map(|c| c.to_string()) {
            if !msg.ends_with(&cause) {
                if !msg.is_empty() {
                    msg.push_str(": ");
                }
                msg.push_str(&cause);
            }
        }
        eprintln!("specula: error: {msg}");
        std::process::exit(1);
    }
}

/// Help and version go to stdout as clap prints them; a malformed command line becomes one
/// line on stderr (clap's message up to its usage block, its lines joined) and exit status 2.
fn usage_error(e: clap::Error) -> ! {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        e.exit();
    }
    let text = e.render().to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:"))
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect();
    eprintln!("specula: {} (specula --help for usage)", message.join("; "));
    std::process::exit(2);
}

fn info() -> Result<()> {
    println!("specula {}", env!("CARGO_PKG_VERSION"));
    #[cfg(feature = "embree")]
    println!("{}", specula::accel::embree::version());
    #[cfg(not(feature = "embree"))]
    println!("Embree: not built in (built with --no-default-features)");
    let names: Vec<&str> = Backend::available().iter().map(|b| b.name()).collect();
    println!(
        "backends: {} (default {})",
        names.join(", "),
        Backend::default().name()
    );
    println!("threads: {}", rayon::current_num_threads());
    Ok(())
}

fn media(file: Option<&Path>) -> Result<()> {
    let lib = match file {
        Some(f) => specula::media::MediaLibrary::load(f)?,
        None => specula::media::MediaLibrary::builtin(),
    };
    for w in lib.warnings() {
        eprintln!("specula: warning: {w}");
    }
    print!("{}", specula::media::report(&lib));
    Ok(())
}

fn bench(args: &bench::BenchArgs) -> Result<()> {
    Ok(bench::bench_command(args)?)
}

fn run_experiment(experiment: ExperimentCommand) -> Result<()> {
    let ExperimentCommand::Roulette { quick, output } = experiment;
    let config = if quick {
        experiment::Config::quick(&output)
    } else {
        experiment::Config::full(&output)
    };
    let report = experiment::roulette_command(&config)?;
    print!("{}", report.markdown());
    eprintln!(
        "specula: wrote {}/roulette.md, roulette.png and roulette.json",
        output.display()
    );
    Ok(())
}

fn render(args: RenderArgs) -> Result<()> {
    if let Some(n) = args.threads {
        check_threads(n)?;
    }
    let t_load = Instant::now();
    let mut scene = match &args.scene {
        Some(p) => Scene::load(p)?,
        None => Scene::default_scene()?,
    };
    {
        let s = &mut scene.settings;
        if let Some(v) = args.spp {
            s.spp = v;
        }
        if let Some((w, h)) = args.size {
            s.width = w;
            s.height = h;
        }
        if let Some(v) = args.seed {
            s.seed = v;
        }
        if let Some(v) = args.max_depth {
            s.max_depth = v;
        }
        if let Some(v) = args.split {
            s.split = v;
        }
        if let Some(v) = args.roulette {
            s.roulette = v;
        }
        if args.spectral {
            s.mode = specula::scene::Mode::Spectral;
        }
        if args.rgb {
            s.mode = specula::scene::Mode::Rgb;
        }
        if let Some(v) = args.exposure {
            s.exposure = v;
        }
        s.variance_image = args.variance.is_some();
    }
    scene.validate_settings()?;
    for w in &scene.warnings {
        if !args.quiet {
            eprintln!("specula: warning: {w}");
        }
    }
    let output = args
        .output
        .clone()
        .or_else(|| scene.output.clone())
        .unwrap_or_else(|| PathBuf::from("specula.png"));
    film::Format::from_path(&output)?;
    if let Some(v) = &args.variance {
        if film::Format::from_path(v)? != film::Format::Exr {
            bail!("{}: the variance image must be an .exr file", v.display());
        }
    }
    let outputs: Vec<&Path> = std::iter::once(output.as_path())
        .chain(args.variance.as_deref())
        .chain(args.stats.as_deref())
        .collect();
    film::output::check_outputs(&outputs, &scene.inputs)?;
    let load_time = t_load.elapsed();

    let backend = args.accel.or(scene.accel).unwrap_or_default();
    let t_build = Instant::now();
    let shapes = scene.shapes();
    let accel = Accel::build(backend, &shapes)?;
    drop(shapes);
    let build_time = t_build.elapsed();

    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().context("cannot start the render threads")?;
    let threads = pool.current_num_threads();

    let settings = scene.settings.clone();
    let pixels = settings.width as u64 * settings.height as u64 * settings.spp as u64;
    let show = !args.quiet && std::io::stderr().is_terminal();
    let bar = if show {
        indicatif::ProgressBar::new(pixels)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // From here the first signal stops the render, which writes what is done; until the
    // outputs are written, a second one aborts without output.
    let progress = |n: u64| bar.inc(n);
    let control = RenderControl {
        cancel: &INTERRUPTED,
        progress: &progress,
        trace_out_of_view: false,
    };
    ON_FIRST_SIGNAL.store(STOP_RENDER, Ordering::SeqCst);
    let out = pool.install(
        || specula::with_traverse!(&accel, a => integrator::render(&scene, a, &settings, &control)),
    );
    ON_FIRST_SIGNAL.store(FINISH_WRITING, Ordering::SeqCst);
    bar.finish_and_clear();

    let mut pixels_out = out.film.pixels();
    let mut variance_out = match args.variance {
        Some(_) => Some(
            out.film
                .variance_image()
                .context("the render kept no per-channel statistics")?,
        ),
        None => None,
    };
    let non_finite = film::zero_non_finite(&mut pixels_out)
        + variance_out
            .as_mut()
            .map_or(0, |v| film::zero_non_finite(v));
    let secs = out.render_time.as_secs_f64();
    let mean = out.film.mean();
    let mean_variance = out.film.mean_variance();
    let stats = RenderStats {
        scene: args
            .scene
            .as_ref()
            .map_or("<default scene>".into(), |p| p.display().to_string()),
        output: output.display().to_string(),
        width: settings.width,
        height: settings.height,
        spp: settings.spp,
        backend: backend.name().into(),
        mode: settings.mode.name().into(),
        threads,
        load_seconds: load_time.as_secs_f64(),
        build_seconds: build_time.as_secs_f64(),
        render_seconds: secs,
        setup_seconds: out.setup_time.as_secs_f64(),
        tile_thread_seconds: out.tile_time.as_secs_f64(),
        busy_fraction: specula::stats::busy_fraction(out.tile_time.as_secs_f64(), threads, secs),
        rays: out.rays,
        total_rays: out.rays.total(),
        mrays_per_second: out.rays.total() as f64 / secs.max(1e-9) / 1e6,
        mean_variance,
        efficiency: specula::stats::efficiency(mean_variance, secs),
        mean_luminance: specula::spectrum::luminance(mean) as f64,
        non_finite_samples: out.rays.non_finite,
        non_finite_values: non_finite,
        complete: out.complete,
    };
    let partial = (!out.complete).then(|| {
        format!(
            "{} of {} pixel samples, {:.1} %",
            out.samples_done,
            out.samples_total,
            100.0 * out.samples_done as f64 / out.samples_total.max(1) as f64
        )
    });
    film::write_image_with(
        &output,
        settings.width,
        settings.height,
        &pixels_out,
        PngOptions {
            exposure: settings.exposure,
        },
        &film::Metadata {
            partial: partial.clone(),
            spp: settings.spp,
            seed: settings.seed,
        },
    )?;
    if let (Some(path), Some(variance)) = (&args.variance, &variance_out) {
        film::write_image_with(
            path,
            settings.width,
            settings.height,
            variance,
            PngOptions::default(),
            &film::Metadata {
                partial: partial.clone(),
                spp: settings.spp,
                seed: settings.seed,
            },
        )?;
    }
    if let Some(path) = &args.stats {
        stats.write_json(path)?;
    }
    if !args.quiet {
        if non_finite > 0 {
            eprintln!(
                "specula: warning: {}: {non_finite} pixel values were not finite (a sum overflowed) and were written as 0",
                output.display()
            );
        }
        eprintln!("specula: {}", stats.summary());
    }
    if let Some(done) = partial {
        eprintln!(
            "specula: the render was interrupted: {} holds a partial image ({done} rendered)",
            output.display()
        );
        std::process::exit(EXIT_INTERRUPTED);
    }
    Ok(())
}

/// The most render threads `--threads` may ask for, per core: more only wait on each other (and
/// tens of thousands take minutes to start, each with its own stack).
const MAX_THREADS_PER_CORE: usize = 16;

/// Refuses a `--threads` of 0, or of more than [`MAX_THREADS_PER_CORE`] times the cores.
fn check_threads(n: usize) -> Result<()> {
    if n == 0 {
        bail!("--threads must be at least 1");
    }
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let max = MAX_THREADS_PER_CORE * cores;
    if n > max {
        bail!(
            "--threads {n} is more than {MAX_THREADS_PER_CORE} times the {cores} core{} of this machine (at most {max})",
            if cores == 1 { "" } else { "s" }
        );
    }
    Ok(())
}

/// A clap parser of one of `all`, by its `name`, listing the names in `--help`.
fn named<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(all.iter().map(|&v| name(v))).map(move |s| {
        *all.iter()
            .find(|&&v| name(v) == s)
            .expect("clap accepts only the listed names")
    })
}
