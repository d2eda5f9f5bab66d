//! Overrides through the less common RON shapes: maps, tuples, named root structs, nested
//! comments, tuple variants.

use std::collections::BTreeMap;

use scenarios::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Doc {
    gains: BTreeMap<String, f64>,
    pair: (f64, u32),
    shape: Shape,
    list: Vec<Option<Shape>>,
}

#[derive(Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
enum Shape {
    Point,
    Segment(f64, f64),
    Circle { radius_m: f64 },
}

const TEXT: &str = r#"
/* a /* nested */ comment */
Doc(
    gains: { "lead": 1.2, "trail": 2.0 }, // line comment with ) and ( inside
    pair: (0.5, 7),
    shape: Segment(1.0e-3, -2.5E+1),
    list: [None, Some(Circle(radius_m: 0.25)), Some(Point)],
)
"#;

fn load(specs: &[&str]) -> Result<Doc, ScenarioError> {
    let o: Vec<Override> = specs.iter().map(|s| s.parse().unwrap()).collect();
    from_str_named_with(TEXT, "syntax.ron", &o)
}

#[test]
fn plain_document_parses() {
    let d = load(&[]).unwrap();
    assert_eq!(d.gains["lead"], 1.2);
    assert_eq!(d.shape, Shape::Segment(1.0e-3, -25.0));
}

#[test]
fn map_keys_tuple_indices_and_variants() {
    let d = load(&[
        "gains.trail=3.5",
        "pair.1=9",
        "shape.1=4.0",
        "list.1.radius_m=0.5",
        "list.0=Some(Point)",
        "Doc.pair.0=0.25",
    ])
    .unwrap();
    assert_eq!(d.gains["trail"], 3.5);
    assert_eq!(d.gains["lead"], 1.2);
    assert_eq!(d.pair, (0.25, 9));
    assert_eq!(d.shape, Shape::Segment(1.0e-3, 4.0));
    assert_eq!(d.list[0], Some(Shape::Point));
    assert_eq!(d.list[1], Some(Shape::Circle { radius_m: 0.5 }));
}

#[test]
fn errors_in_odd_places() {
    let e = load(&["gains.middle=1"]).unwrap_err().to_string();
    assert!(
        e.contains("`gains` is a map without the key `middle`"),
        "{e}"
    );
    let e = load(&["list.2.radius_m=1"]).unwrap_err().to_string();
    assert!(
        e.contains("`list.2` is `Point`, which has no field `radius_m`"),
        "{e}"
    );
    // Type error inside a tuple variant: located at the element.
    let t = TEXT.replace("-2.5E+1", "\"x\"");
    let e = from_str_named::<Doc>(&t, "syntax.ron")
        .unwrap_err()
        .to_string();
    assert_eq!(e, "syntax.ron:6:28: field shape.1: Expected float");
}
