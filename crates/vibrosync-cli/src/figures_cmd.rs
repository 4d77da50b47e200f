//! `vibrosync figures`: data (CSV) and pictures (PNG, SVG) of the paper's Figs. 2-7 from the
//! averaged theory. The data come from `vibrosync::theory::figures`; this module only writes
//! CSV and hands the curves to the plotting module.

use crate::plot::{self, Figure, HeatMap, Panel, Series, Style};
use crate::terminal::say;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::theory::figures::{self, FigureData, FigureOptions, RegionMap};
use vibrosync::theory::Formulas;

/// Arguments of `figures`.
pub struct FiguresArgs<'a> {
    /// Output directory.
    pub out: &'a Path,
    /// Use the formulas as printed in the paper.
    pub as_printed: bool,
}

/// Runs the command.
pub fn run(args: &FiguresArgs) -> Result<()> {
    let opts = FigureOptions {
        formulas: if args.as_printed {
            Formulas::AsPrinted
        } else {
            Formulas::Corrected
        },
        ..FigureOptions::default()
    };
    let base = figures::paper_machine()?;
    let dir = crate::output::RunDir::begin(args.out, "figures")?;
    let map = figures::fig3(&base, &opts);
    write_region_map(&map, dir.path())?;
    for fig in figures::line_figures(&base, &opts) {
        write_figure(&fig, dir.path())?;
    }
    dir.commit()?;
    say!(
        "wrote Figs. 2-7 ({} formulas, {} r/min) to {}",
        if args.as_printed {
            "as-printed"
        } else {
            "corrected"
        },
        opts.speed_rpm,
        args.out.display()
    );
    Ok(())
}

/// CSV in long form: panel, curve, x, y, buildable.
pub fn figure_csv(fig: &FigureData) -> String {
    let mut s = String::from("panel,curve,x,y,buildable\n");
    for p in &fig.panels {
        for c in &p.curves {
            for k in 0..c.x.len() {
                let _ = writeln!(
                    s,
                    "\"{}\",\"{}\",{},{},{}",
                    p.title, c.label, c.x[k], c.y[k], c.buildable[k] as u8
                );
            }
        }
    }
    s
}

fn write_figure(fig: &FigureData, out: &Path) -> Result<()> {
    crate::output::write_atomic(
        &out.join(format!("{}.csv", fig.id)),
        figure_csv(fig).as_bytes(),
    )?;
    let panels = fig
        .panels
        .iter()
        .map(|p| Panel {
            title: p.title.clone(),
            x_label: p.x_label.clone(),
            y_label: p.y_label.clone(),
            series: p
                .curves
                .iter()
                .map(|c| Series {
                    label: c.label.clone(),
                    x: c.x.clone(),
                    y: c.y.clone(),
                    style: if c.dashed { Style::Dashed } else { Style::Line },
                })
                .collect(),
            x_range: p.x_range,
            y_range: p.y_range,
            shade_x: p.not_buildable.clone(),
        })
        .collect::<Vec<_>>();
    let columns = if panels.len() > 1 { 2 } else { 1 };
    let figure = Figure {
        title: fig.title.clone(),
        panels,
        columns,
        panel_size: (640, 420),
    };
    plot::draw_figure(&figure, &out.join(&fig.id))
}

fn write_region_map(map: &RegionMap, out: &Path) -> Result<()> {
    let mut s = String::from("r_psi,eta,region,label\n");
    for (iy, e) in map.eta.iter().enumerate() {
        for (ix, r) in map.r_psi.iter().enumerate() {
            let code = map.region[iy * map.r_psi.len() + ix];
            let label = map
                .categories
                .iter()
                .find(|c| c.0 == code)
                .map(|c| c.1.as_str())
                .unwrap_or("");
            let _ = writeln!(s, "{r},{e},{code},\"{label}\"");
        }
    }
    crate::output::write_atomic(&out.join("fig3.csv"), s.as_bytes())?;
    let heat = HeatMap {
        title: map.title.clone(),
        x_label: "r_psi = l0 / l_psi".into(),
        y_label: "eta = m2 / m1".into(),
        x: map.r_psi.clone(),
        y: map.eta.clone(),
        values: map.region.clone(),
        color_label: "region".into(),
        categories: Some(map.categories.clone()),
        overlay: vec![Series {
            label: map.r_psi_max.label.clone(),
            x: map.r_psi_max.x.clone(),
            y: map.r_psi_max.y.clone(),
            style: Style::Line,
        }],
    };
    plot::draw_heatmap(&heat, &out.join("fig3"))
}
