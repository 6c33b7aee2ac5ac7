//! Malformed device maps and bench configs get errors that name the file and the field.

use std::path::Path;

use vibrotwin::bench::{Bench, Recipe};
use vibrotwin::devices::regmap::{RegisterMap, DEFAULT_MAP_TOML};

fn map_err(edit: impl Fn(&str) -> String) -> String {
    let text = edit(DEFAULT_MAP_TOML);
    RegisterMap::parse(Path::new("hev50.toml"), &text)
        .expect_err("must be refused")
        .to_string()
}

#[test]
fn register_map_errors_name_the_field() {
    let e = map_err(|t| t.replacen("unit = \"mm\"", "unit = \"um\"", 1));
    assert!(
        e.contains("hev50.toml") && e.contains("amplitude_setpoint.unit"),
        "{e}"
    );
    let e = map_err(|t| t.replacen("scale = 0.01", "scale = -0.01", 1));
    assert!(e.contains("frequency_setpoint.scale"), "{e}");
    let e = map_err(|t| {
        t.replacen(
            "address = 1\ntable = \"holding\"",
            "address = 0\ntable = \"holding\"",
            1,
        )
    });
    assert!(
        e.contains("amplitude_setpoint.address") && e.contains("frequency_setpoint"),
        "{e}"
    );
    let e = map_err(|t| t.replacen("fault_bit = 1", "fault_bit = 0", 1));
    assert!(e.contains("status"), "{e}");
    let e = map_err(|t| t.replacen("slave_id = 1", "slave_id = 1\nslave = 2", 1));
    assert!(e.contains("unknown field") && e.contains("slave"), "{e}");
    let e = map_err(|t| {
        t.replacen(
            "[drive_current]\naddress = 2\ntable = \"input\"\n",
            "[drive_current]\ntable = \"input\"\n",
            1,
        )
    });
    assert!(e.contains("missing field") && e.contains("address"), "{e}");
    let e = map_err(|t| t.replacen("parity = \"even\"", "parity = \"mark\"", 1));
    assert!(e.contains("parity") || e.contains("mark"), "{e}");
}

fn write_bench(dir: &Path, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text =
        std::fs::read_to_string(root.join("configs/devices/bench.toml")).expect("bench.toml");
    let map = root.join("configs/devices/hev50.toml");
    let text = text.replace(
        "register_map = \"hev50.toml\"",
        &format!("register_map = {:?}", map.display().to_string()),
    );
    let p = dir.join("bench.toml");
    std::fs::write(&p, edit(&text)).expect("write");
    p
}

#[test]
fn bench_config_and_recipe_errors_name_the_field() {
    let dir = tempfile::tempdir().expect("tmp");
    let ok = write_bench(dir.path(), |t| t.to_string());
    let bench = Bench::load(&ok).expect("shipped config is valid");

    let p = write_bench(dir.path(), |t| {
        t.replace("max_amplitude_mm = 1.0", "max_amplitude_mm = -1.0")
    });
    let e = Bench::load(&p).expect_err("negative").to_string();
    assert!(e.contains("limits.max_amplitude_mm"), "{e}");
    let p = write_bench(dir.path(), |t| {
        t.replace("timeout_ms = 200", "timeout = 200")
    });
    let e = Bench::load(&p).expect_err("unitless").to_string();
    assert!(e.contains("unknown field `timeout`"), "{e}");
    let p = write_bench(dir.path(), |t| {
        t.replace(
            "response_time_constant_s = 0.0015",
            "response_time_constant_s = -0.0015",
        )
    });
    let e = Bench::load(&p).expect_err("negative lag").to_string();
    assert!(e.contains("laser.response_time_constant_s"), "{e}");
    let p = write_bench(dir.path(), |t| {
        t.replace("interval_ms = 20", "interval = 20")
    });
    let e = Bench::load(&p).expect_err("unitless").to_string();
    assert!(e.contains("unknown field `interval`"), "{e}");
    let p = write_bench(dir.path(), |t| {
        t.replace("register_map = ", "register_map = \"nope.toml\"\n#")
    });
    let e = Bench::load(&p).expect_err("no map").to_string();
    assert!(e.contains("nope.toml") && e.contains("cannot read"), "{e}");

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("configs/recipes/paper.toml")).expect("recipe");
    let r = dir.path().join("r.toml");
    std::fs::write(
        &r,
        text.replacen("amplitude_mm = 0.40", "amplitude_mm = 0.90", 1),
    )
    .expect("write");
    let e = Recipe::load(&r, &bench.config.limits)
        .expect_err("too hard")
        .to_string();
    assert!(
        e.contains("setpoint[1]") && e.contains("acceleration"),
        "{e}"
    );
    std::fs::write(
        &r,
        text.replacen("frequency_hz = 60.0", "frequency_hz = \"60\"", 1),
    )
    .expect("write");
    let e = Recipe::load(&r, &bench.config.limits)
        .expect_err("string")
        .to_string();
    assert!(e.contains("frequency_hz"), "{e}");
    // two setpoints that would write the same run folder
    std::fs::write(
        &r,
        text.replacen("amplitude_mm = 0.40", "amplitude_mm = 0.30", 1),
    )
    .expect("write");
    let e = Recipe::load(&r, &bench.config.limits)
        .expect_err("same id")
        .to_string();
    assert!(
        e.contains("setpoint[1]") && e.contains("paper-A0.30_f50"),
        "{e}"
    );
}
