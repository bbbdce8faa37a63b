//! The README's Python snippet, and the `mcap` Python package's protobuf
//! decoder on the image topics, run on a recorded log. Skipped (with a
//! message) where `python3` lacks `mcap`, `mcap-protobuf-support` or `numpy`;
//! `UMWELT_PYTHON` names another interpreter (e.g. a virtualenv's).

use std::path::Path;
use std::process::Command;

use umwelt_explore::Agent;
use umwelt_record::RecordOptions;

use crate::common::{record, world_2d};

fn python() -> Option<String> {
    let python = std::env::var("UMWELT_PYTHON").unwrap_or_else(|_| "python3".into());
    let found = Command::new(&python)
        .args(["-c", "import mcap, mcap_protobuf, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        eprintln!(
            "skipped: {python} lacks mcap, mcap-protobuf-support or numpy \
             (pip install mcap mcap-protobuf-support numpy)"
        );
    }
    found.then_some(python)
}

fn run(python: &str, script: &str, log: &Path) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("script.py");
    std::fs::write(&file, script).unwrap();
    let out = Command::new(python).arg(&file).arg(log).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The first ```python block of the README.
fn readme_snippet() -> String {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let start = readme.find("```python\n").expect("a python block") + "```python\n".len();
    readme[start..][..readme[start..].find("```").unwrap()].to_string()
}

const IMAGES: &str = r#"
import sys
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

with open(sys.argv[1], "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    images, salient, stated = 0, {}, {}
    for schema, channel, message, decoded in reader.iter_decoded_messages(
        topics=["/scene/image", "/scene/annotations", "/scene/stats"]
    ):
        if channel.topic == "/scene/image":
            assert schema.name == "foxglove.RawImage" and decoded.encoding == "mono8"
            assert len(decoded.data) == decoded.step * decoded.height
            images += 1
        elif channel.topic == "/scene/annotations":
            assert schema.name == "foxglove.ImageAnnotations"
            salient[message.log_time] = len(decoded.points[0].points)
        else:
            stated[message.log_time] = decoded.salient_readings
assert salient == stated
print(f"{images} images, {len(salient)} annotated")
"#;

#[test]
fn the_readme_snippet_and_the_python_protobuf_decoder_read_a_log() {
    let Some(python) = python() else { return };
    let agent = Agent::new(world_2d(), 5, 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("py.mcap");
    record(&agent, &log, 8, 2, RecordOptions::default());
    let scenes = agent.plan.len();
    let out = run(&python, &readme_snippet(), &log);
    assert!(
        out.starts_with(&format!(
            "{scenes} scenes, {} entries, counts match the log: True",
            agent.memory.len()
        )),
        "{out}"
    );
    let out = run(&python, IMAGES, &log);
    assert_eq!(out.trim(), format!("{scenes} images, {scenes} annotated"));
}
