//! Every figure type, rendered from small real runs: each is a complete SVG carrying the series its
//! legend promises, and `report.html` names every figure of its folder.

use std::path::Path;

mod cli_common;
use cli_common::{ok, ROOT};

fn svg(path: &Path, series: &[&str]) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        text.trim_start().starts_with("<svg") && text.trim_end().ends_with("</svg>"),
        "{} is not a complete SVG",
        path.display()
    );
    assert!(
        text.contains("<path") || text.contains("<polyline") || text.contains("<circle"),
        "{} draws nothing",
        path.display()
    );
    for s in series {
        assert!(
            text.contains(s),
            "{} lacks the series '{s}'",
            path.display()
        );
    }
}

fn report_names_every_figure(dir: &Path) {
    ok(&["report", dir.to_str().unwrap()]);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".svg") {
            assert!(
                html.contains(&format!("<h2>{name}</h2>")),
                "report.html does not name {name}"
            );
        }
    }
}

#[test]
fn every_figure_type_renders() {
    let t = tempfile::tempdir().unwrap();
    let d = |n: &str| t.path().join(n);
    let (an, sw, mi, po, si) = (
        d("analyze"),
        d("sweep"),
        d("mission"),
        d("pod"),
        d("simulate"),
    );
    ok(&[
        "analyze",
        &format!("{ROOT}/designs/graupner-cam-10x8.toml"),
        "--j",
        "0:2:0.25",
        "--sections",
        "-q",
        "--out",
        an.to_str().unwrap(),
    ]);
    svg(
        &an.join("analyze.svg"),
        &[
            "η, free",
            "η, fixed δβ = 0",
            "10·CT, free",
            "10·CP, fixed δβ = 0",
            "δβ, free",
            "lower stop -30°",
        ],
    );
    svg(
        &an.join("sections.svg"),
        &[
            "angle of attack α [deg]",
            "lift coefficient cl",
            "J 0.000",
            "J 2.000",
        ],
    );
    report_names_every_figure(&an);

    ok(&[
        "sweep",
        &format!("{ROOT}/tests/data/spaces/small.space.toml"),
        "--backend",
        "cpu",
        "-q",
        "--distributions",
        "--out",
        sw.to_str().unwrap(),
    ]);
    svg(
        &sw.join("pareto.svg"),
        &["Pareto rank 1", "fixed-pitch twins", "free designs"],
    );
    svg(
        &sw.join("eta_j.svg"),
        &["best fixed-pitch twin at each J", "design "],
    );
    svg(
        &sw.join("sensitivity.svg"),
        &[
            "cm0",
            "static_margin",
            "straight_chord_fraction",
            "chord_scale",
        ],
    );
    report_names_every_figure(&sw);

    ok(&[
        "mission",
        &format!("{ROOT}/designs/serrano-dep-uav.aircraft.toml"),
        &format!("{ROOT}/designs/da4052-40mm.toml"),
        "-q",
        "--out",
        mi.to_str().unwrap(),
    ]);
    svg(
        &mi.join("power_speed.svg"),
        &["total shaft power [W]", ", free", ", fixed"],
    );
    report_names_every_figure(&mi);

    ok(&[
        "pod",
        sw.join("distributions/dT_dr_N_per_m.csv").to_str().unwrap(),
        "--params",
        "static_margin,cm0,chord_scale,straight_chord_fraction,J",
        "--modes",
        "4",
        "--quiet",
        "--out",
        po.to_str().unwrap(),
    ]);
    svg(&po.join("energy.svg"), &["energy fraction"]);
    svg(&po.join("modes.svg"), &[]);
    report_names_every_figure(&po);

    // PNG on request: every SVG of the folder rasterised (bundled font), valid PNG of the SVG's size.
    ok(&["report", an.to_str().unwrap(), "--png"]);
    for name in ["analyze", "sections"] {
        let png = std::fs::read(an.join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}.png is not a PNG");
        let width = u32::from_be_bytes([png[16], png[17], png[18], png[19]]);
        assert_eq!(width, 900, "{name}.png width");
        assert!(png.len() > 20_000, "{name}.png is nearly empty");
    }
    ok(&[
        "simulate",
        &format!("{ROOT}/designs/heinzen-dynamic-electric.sim.toml"),
        "--quiet",
        "--out",
        si.to_str().unwrap(),
    ]);
    svg(&si.join("simulate.svg"), &[]);
    report_names_every_figure(&si);
}
