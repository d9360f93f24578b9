//! `specula bench`: traversal throughput of every backend on meshes, as a table and a chart.
//! The ray sets and the timed runner are in [`suite`], which the criterion benches in
//! `benches/` include as well.

// The benches in benches/ include this file too and use parts the command does not.
#[allow(dead_code)]
pub mod suite;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use specula::{Error, Result};

use suite::*;

impl Report {
    /// The Mrays/s (wall clock, CPU) of the "embree" single-ray row (else the first row) of the
    /// same mesh, ray set and thread count: the reference of the ratio columns.
    fn reference(&self, row: &Row) -> (f64, f64) {
        let same = |r: &&Row| r.mesh == row.mesh && r.kind == row.kind && r.threads == row.threads;
        self.rows
            .iter()
            .filter(same)
            .find(|r| r.variant == "embree")
            .or_else(|| self.rows.iter().find(same))
            .map_or((f64::NAN, f64::NAN), |r| {
                (r.timing.mrays(), r.timing.mrays_cpu())
            })
    }

    /// The report as Markdown: circumstances, build times, then one table row per measurement
    /// (median Mrays/s, range of the passes, ratio to Embree single rays, the same per CPU
    /// second, hit count).
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "Machine: {}", self.machine);
        let _ = writeln!(
            s,
            "Load average (1/5/15 min): {} before, {} after",
            self.load_before, self.load_after
        );
        let _ = writeln!(s, "Settings: {}", self.settings);
        let _ = writeln!(
            s,
            "Median of {} passes per line, backends interleaved pass by pass; chunks of {CHUNK} rays per thread.\n",
            self.reps
        );
        let _ = writeln!(s, "| mesh | triangles | build (s) |");
        let _ = writeln!(s, "|---|---:|---|");
        for b in &self.builds {
            let t: Vec<String> = b
                .seconds
                .iter()
                .map(|(n, t)| format!("{n} {t:.3}"))
                .collect();
            let _ = writeln!(s, "| {} | {} | {} |", b.mesh, b.triangles, t.join(", "));
        }
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "| mesh | rays | threads | backend | Mrays/s | range | × embree | Mrays/CPU-s | × embree (CPU) | hits |"
        );
        let _ = writeln!(s, "|---|---|---:|---|---:|---:|---:|---:|---:|---:|");
        for r in &self.rows {
            let (lo, hi) = r.timing.mrays_range();
            let (reference, reference_cpu) = self.reference(r);
            let _ = writeln!(
                s,
                "| {} | {} {} | {} | {} | {:.2} | {:.2}–{:.2} | {:.2} | {:.2} | {:.2} | {} |",
                r.mesh,
                r.kind.name(),
                r.timing.rays,
                r.threads,
                r.variant,
                r.timing.mrays(),
                lo,
                hi,
                r.timing.mrays() / reference,
                r.timing.mrays_cpu(),
                r.timing.mrays_cpu() / reference_cpu,
                r.hits
            );
        }
        s
    }

    /// A PNG chart: one panel per mesh, ray set and thread count, one bar per variant
    /// (median Mrays/s, labelled), colours by variant.
    pub fn write_chart(&self, path: &Path) -> Result<()> {
        use plotters::prelude::*;
        let mut groups: Vec<(String, RayKind, usize)> = Vec::new();
        for r in &self.rows {
            let g = (r.mesh.clone(), r.kind, r.threads);
            if !groups.contains(&g) {
                groups.push(g);
            }
        }
        let mut variants: Vec<String> = Vec::new();
        for r in &self.rows {
            if !variants.contains(&r.variant) {
                variants.push(r.variant.clone());
            }
        }
        let palette = [
            RGBColor(31, 119, 180),
            RGBColor(174, 199, 232),
            RGBColor(107, 174, 214),
            RGBColor(8, 69, 148),
            RGBColor(255, 127, 14),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
        ];
        let colour = |v: &str| {
            let i = variants.iter().position(|x| x == v).unwrap_or(0);
            palette[i % palette.len()]
        };
        let cols = groups.len().clamp(1, 3);
        let rows_n = groups.len().div_ceil(cols).max(1);
        let (pw, ph) = (520u32, 300u32);
        let header = 60u32;
        let (w, h) = (pw * cols as u32, ph * rows_n as u32 + header);
        let title = format!("specula bench — {}", self.machine);
        let sub = format!(
            "median Mrays/s of {} passes; load {} → {}",
            self.reps, self.load_before, self.load_after
        );
        super::chart::write_png_chart(path, w, h, |root| {
            let e = |e: &dyn std::fmt::Display| e.to_string();
            let (top, body) = root.split_vertically(header);
            top.draw(&Text::new(
                title.clone(),
                (10, 8),
                (super::chart::FONT, super::chart::TITLE).into_font(),
            ))
            .map_err(|x| e(&x))?;
            top.draw(&Text::new(
                sub.clone(),
                (10, 34),
                (super::chart::FONT, super::chart::SUBTITLE).into_font(),
            ))
            .map_err(|x| e(&x))?;
            let panels = body.split_evenly((rows_n, cols));
            for ((mesh, kind, threads), panel) in groups.iter().zip(panels.iter()) {
                let bars: Vec<&Row> = self
                    .rows
                    .iter()
                    .filter(|r| &r.mesh == mesh && r.kind == *kind && r.threads == *threads)
                    .collect();
                let ymax = bars
                    .iter()
                    .map(|r| r.timing.mrays())
                    .fold(0.0, f64::max)
                    .max(1e-3)
                    * 1.18;
                let labels: Vec<String> = bars.iter().map(|r| r.variant.clone()).collect();
                let n = bars.len();
                let caption = format!(
                    "{mesh} · {} · {threads} thread{}",
                    kind.name(),
                    if *threads == 1 { "" } else { "s" }
                );
                let mut chart = ChartBuilder::on(panel)
                    .caption(caption, (super::chart::FONT, super::chart::CAPTION))
                    .margin(8)
                    .x_label_area_size(28)
                    .y_label_area_size(44)
                    .build_cartesian_2d((0..n.max(2) - 1).into_segmented(), 0.0..ymax)
                    .map_err(|x| e(&x))?;
                chart
                    .configure_mesh()
                    .disable_x_mesh()
                    .y_max_light_lines(1)
                    .y_desc("Mrays/s")
                    .x_labels(n)
                    .x_label_formatter(&|v| match v {
                        SegmentValue::CenterOf(i) | SegmentValue::Exact(i) => {
                            labels.get(*i).cloned().unwrap_or_default()
                        }
                        SegmentValue::Last => String::new(),
                    })
                    .label_style((super::chart::FONT, super::chart::LABEL))
                    .axis_desc_style((super::chart::FONT, super::chart::AXIS))
                    .draw()
                    .map_err(|x| e(&x))?;
                chart
                    .draw_series(bars.iter().enumerate().map(|(i, r)| {
                        let mut bar = Rectangle::new(
                            [
                                (SegmentValue::Exact(i), 0.0),
                                (SegmentValue::Exact(i + 1), r.timing.mrays()),
                            ],
                            colour(&r.variant).filled(),
                        );
                        bar.set_margin(0, 0, 6, 6);
                        bar
                    }))
                    .map_err(|x| e(&x))?;
                chart
                    .draw_series(bars.iter().enumerate().map(|(i, r)| {
                        Text::new(
                            format!("{:.1}", r.timing.mrays()),
                            (SegmentValue::CenterOf(i), r.timing.mrays() + 0.02 * ymax),
                            TextStyle::from((super::chart::FONT, super::chart::LABEL).into_font())
                                .pos(plotters::style::text_anchor::Pos::new(
                                    plotters::style::text_anchor::HPos::Center,
                                    plotters::style::text_anchor::VPos::Bottom,
                                )),
                        )
                    }))
                    .map_err(|x| e(&x))?;
            }
            Ok(())
        })
    }
}

/// `specula bench`: traversal throughput of every backend on a mesh, as a table and a chart.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Mesh file (.off or .obj); may be repeated. Default: models/assets/bunny00.off.
    #[arg(long = "mesh", value_name = "FILE")]
    pub meshes: Vec<PathBuf>,
    /// Subdivide the meshes N times before measuring (1→4 midpoint split: ×4^N triangles).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub subdivide: u32,
    /// The standard suite: elephant, bunny00, refined_elephant, armadillo, ChineseDragon-10kv
    /// from models/assets and refined_elephant subdivided twice (1.42 M triangles).
    #[arg(long, conflicts_with_all = ["meshes", "subdivide"])]
    pub suite: bool,
    /// Ray sets, comma-separated.
    #[arg(long = "rays", value_parser = super::named(&RayKind::ALL, RayKind::name), value_delimiter = ',', default_values_t = RayKind::ALL.to_vec())]
    pub kinds: Vec<RayKind>,
    /// Thread counts, comma-separated. Default: 1 and all cores.
    #[arg(long, value_delimiter = ',', value_name = "N")]
    pub threads: Vec<usize>,
    /// Timed passes per backend (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub reps: usize,
    /// Camera resolution (SIZE × SIZE rays; the incoherent set has as many).
    #[arg(long, default_value_t = SIZE)]
    pub size: u32,
    /// Leave out the Embree packet variants (4/8/16) of the camera and incoherent rays.
    #[arg(long)]
    pub no_packets: bool,
    /// The chart (PNG).
    #[arg(long, default_value = "bench.png", value_name = "FILE.png")]
    pub chart: PathBuf,
    /// Also write the table (Markdown) to this file.
    #[arg(long, value_name = "FILE.md")]
    pub table: Option<PathBuf>,
    /// Folder of the suite's meshes.
    #[arg(long, default_value = "models/assets", value_name = "DIR")]
    pub assets: PathBuf,
}

/// Loads the meshes `args` names.
pub fn load_meshes(args: &BenchArgs) -> Result<Vec<Mesh>> {
    let specs: Vec<(PathBuf, u32)> = if args.suite {
        SUITE
            .iter()
            .map(|(m, s)| (args.assets.join(format!("{m}.off")), *s))
            .collect()
    } else if args.meshes.is_empty() {
        vec![(args.assets.join("bunny00.off"), args.subdivide)]
    } else {
        args.meshes
            .iter()
            .map(|m| (m.clone(), args.subdivide))
            .collect()
    };
    specs
        .iter()
        .map(|(path, sub)| {
            if !path.exists() {
                return Err(Error::invalid(format!(
                    "{}: no such mesh (scripts/setup.sh --no-apt fetches the test meshes into models/assets)",
                    path.display()
                )));
            }
            Mesh::load(path, *sub)
        })
        .collect()
}

/// Runs `specula bench`: prints progress to stderr, the table to stdout, writes the chart (and
/// the table, if asked).
pub fn bench_command(args: &BenchArgs) -> Result<()> {
    if args.reps == 0 || args.size == 0 || args.threads.contains(&0) {
        return Err(Error::invalid(
            "--reps, --size and --threads must be at least 1",
        ));
    }
    specula::film::Format::from_path(&args.chart)?;
    let meshes = load_meshes(args)?;
    let inputs: Vec<PathBuf> = meshes.iter().flat_map(|m| m.inputs.clone()).collect();
    let outputs: Vec<&Path> = std::iter::once(args.chart.as_path())
        .chain(args.table.as_deref())
        .collect();
    specula::film::output::check_outputs(&outputs, &inputs)?;
    let config = Config {
        kinds: args.kinds.clone(),
        threads: if args.threads.is_empty() {
            default_threads()
        } else {
            args.threads.clone()
        },
        reps: args.reps,
        size: args.size,
        packets: !args.no_packets,
    };
    let report = run(&meshes, &config, &mut |m| eprintln!("specula bench: {m}"))?;
    let table = report.table();
    print!("{table}");
    if let Some(path) = &args.table {
        specula::film::write_atomic(path, table.as_bytes())?;
    }
    report.write_chart(&args.chart)?;
    eprintln!("specula bench: chart written to {}", args.chart.display());
    Ok(())
}

#[cfg(test)]
mod tests;
