//! The shipped Foxglove layout (`assets/foxglove/locoman-layout.json`) stays true to the log:
//! every plotted or charted path names a channel the log writes and fields its schema has, and
//! the 3D panel follows a frame that `/tf` places.

use foxglove::Encode;
use locoman_log::messages::{BaseStates, Controller, Joints, Sensors};
use locoman_log::topics;

fn paths(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(map) => {
            for (k, x) in map {
                match (k.as_str(), x.as_str()) {
                    ("value", Some(s)) if s.starts_with('/') => out.push(s.to_string()),
                    _ => paths(x, out),
                }
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|x| paths(x, out)),
        _ => {}
    }
}

#[test]
fn the_layout_names_channels_and_fields_the_log_writes() {
    let text = include_str!("../../../assets/foxglove/locoman-layout.json");
    let layout: serde_json::Value = serde_json::from_str(text).unwrap();
    let mut found = Vec::new();
    paths(&layout, &mut found);
    assert!(found.len() >= 8, "{found:?}");
    let schema = |topic: &str| {
        match topic {
            topics::CONTROLLER => Controller::get_schema(),
            topics::JOINTS => Joints::get_schema(),
            topics::SENSORS => Sensors::get_schema(),
            topics::BASE => BaseStates::get_schema(),
            other => panic!("the layout plots {other}, which the log does not write per tick"),
        }
        .expect("a schema")
        .data
        .into_owned()
    };
    for path in &found {
        let (topic, fields) = path.split_once('.').expect("topic.field");
        let descriptor = schema(topic);
        for field in fields.split('.') {
            let name = field.split('[').next().unwrap();
            assert!(
                descriptor.windows(name.len()).any(|w| w == name.as_bytes()),
                "{path}: no field `{name}` in {topic}'s schema"
            );
        }
    }
    // The 3D panel follows the floating base's body frame.
    let follow = text
        .split("\"followTf\": \"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .expect("the 3D panel follows a frame");
    let model = locoman_model::assets::locoman();
    assert!(
        model
            .frames
            .iter()
            .any(|f| f.name == follow && f.parent_joint == 1),
        "{follow} is not the base's body"
    );
}
