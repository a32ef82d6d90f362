//! Mission, path and controller files as a user might spoil them, generated from the
//! shipped files (structure-aware: keys removed or added, values replaced by other
//! types, NaN, infinities, extremes, or scaled), sometimes with the text itself damaged.

use proptest::prelude::*;
use toml::Value;

use crate::samples::nasty_f64;

#[derive(Debug, Clone)]
pub enum Leaf {
    Float(f64),
    Int(i64),
    Text(String),
    Bool(bool),
    Floats(Vec<f64>),
    Table,
}

/// One edit of one node of the file's tree.
#[derive(Debug, Clone)]
pub enum Edit {
    Remove,
    Replace(Leaf),
    /// A number multiplied: near-valid values (a rate of 1e5 Hz, a negative step).
    Scale(f64),
    /// A key added to a table (or next to a value, in its table).
    Add(String, Leaf),
}

/// Damage to the text after the edits: a byte flipped, deleted or inserted.
#[derive(Debug, Clone)]
pub enum TextEdit {
    Flip(usize, u8),
    Delete(usize),
    Insert(usize, u8),
}

#[derive(Debug, Clone)]
pub struct Spoiled {
    /// Which shipped file, modulo their number.
    pub base: usize,
    /// Node index (modulo the number of nodes) and what is done to it.
    pub edits: Vec<(usize, Edit)>,
    pub text: Vec<TextEdit>,
}

fn leaf() -> impl Strategy<Value = Leaf> {
    let words = prop_oneof![
        Just(String::new()),
        Just("circle".to_owned()),
        Just("realtime".to_owned()),
        Just("b".to_owned()),
        Just("../../nonexistent.toml".to_owned()),
        Just("tcp/127.0.0.1:99999".to_owned()),
        Just("\u{0}\u{7f}é".to_owned()),
        "[a-z_]{1,12}",
    ];
    prop_oneof![
        4 => nasty_f64().prop_map(Leaf::Float),
        2 => prop_oneof![Just(i64::MAX), Just(i64::MIN), Just(-1i64), Just(0), -10..10_000i64]
            .prop_map(Leaf::Int),
        2 => words.prop_map(Leaf::Text),
        1 => any::<bool>().prop_map(Leaf::Bool),
        1 => prop::collection::vec(nasty_f64(), 0..4).prop_map(Leaf::Floats),
        1 => Just(Leaf::Table),
    ]
}

fn edit() -> impl Strategy<Value = Edit> {
    let keys = prop_oneof![
        Just("rate_hz"),
        Just("duration"),
        Just("cpus"),
        Just("scenario"),
        Just("damping"),
        Just("current"),
        Just("sea_state"),
        Just("ramp_duration"),
        Just("step"),
        Just("omega_n"),
        Just("waypoints"),
    ]
    .prop_map(str::to_owned)
    .boxed();
    let factor = prop_oneof![
        Just(-1.0),
        Just(0.0),
        Just(1e-9),
        Just(1e9),
        Just(10.0),
        Just(0.1),
        Just(1.0001),
        -10.0..10.0f64,
    ];
    prop_oneof![
        2 => Just(Edit::Remove),
        3 => leaf().prop_map(Edit::Replace),
        3 => factor.prop_map(Edit::Scale),
        1 => (prop_oneof![keys, "[a-z_]{1,10}".boxed()], leaf()).prop_map(|(k, l)| Edit::Add(k, l)),
    ]
}

fn text_edit() -> impl Strategy<Value = TextEdit> {
    prop_oneof![
        (any::<usize>(), 1..=255u8).prop_map(|(i, b)| TextEdit::Flip(i, b)),
        any::<usize>().prop_map(TextEdit::Delete),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| TextEdit::Insert(i, b)),
    ]
}

pub fn spoiled() -> impl Strategy<Value = Spoiled> {
    (
        any::<usize>(),
        prop::collection::vec((any::<usize>(), edit()), 1..5),
        prop_oneof![
            4 => Just(Vec::new()),
            1 => prop::collection::vec(text_edit(), 1..4),
        ],
    )
        .prop_map(|(base, edits, text)| Spoiled { base, edits, text })
}

#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

fn paths(value: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    out.push(prefix.clone());
    match value {
        Value::Table(t) => {
            for (k, v) in t {
                prefix.push(Step::Key(k.clone()));
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                prefix.push(Step::Index(i));
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn node<'a>(root: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(root, |v, step| match (step, v) {
        (Step::Key(k), Value::Table(t)) => t.get_mut(k),
        (Step::Index(i), Value::Array(a)) => a.get_mut(*i),
        _ => None,
    })
}

fn value_of(leaf: &Leaf) -> Value {
    match leaf {
        Leaf::Float(v) => Value::Float(*v),
        Leaf::Int(v) => Value::Integer(*v),
        Leaf::Text(s) => Value::String(s.clone()),
        Leaf::Bool(b) => Value::Boolean(*b),
        Leaf::Floats(v) => Value::Array(v.iter().map(|&x| Value::Float(x)).collect()),
        Leaf::Table => Value::Table(Default::default()),
    }
}

fn apply(root: &mut Value, path: &[Step], edit: &Edit) {
    match edit {
        Edit::Remove => {
            let Some((last, parent)) = path.split_last() else {
                return;
            };
            match (node(root, parent), last) {
                (Some(Value::Table(t)), Step::Key(k)) => {
                    t.remove(k);
                }
                (Some(Value::Array(a)), Step::Index(i)) if *i < a.len() => {
                    a.remove(*i);
                }
                _ => {}
            }
        }
        Edit::Replace(leaf) => {
            if let Some(v) = node(root, path) {
                *v = value_of(leaf);
            }
        }
        Edit::Scale(f) => match node(root, path) {
            Some(Value::Float(v)) => *v *= f,
            Some(v @ Value::Integer(_)) => {
                let Value::Integer(i) = *v else {
                    unreachable!()
                };
                let scaled = i as f64 * f;
                *v = if scaled.fract() == 0.0 && scaled.abs() < 9e18 {
                    Value::Integer(scaled as i64)
                } else {
                    Value::Float(scaled)
                };
            }
            _ => {}
        },
        Edit::Add(key, leaf) => {
            let mut at = path.to_vec();
            loop {
                match node(root, &at) {
                    Some(Value::Table(t)) => {
                        t.insert(key.clone(), value_of(leaf));
                        return;
                    }
                    _ if at.pop().is_some() => {}
                    _ => return,
                }
            }
        }
    }
}

fn damage(text: String, edits: &[TextEdit]) -> String {
    let mut bytes = text.into_bytes();
    for e in edits {
        let n = bytes.len().max(1);
        match *e {
            TextEdit::Flip(i, b) if !bytes.is_empty() => bytes[i % n] ^= b,
            TextEdit::Delete(i) if !bytes.is_empty() => {
                bytes.remove(i % n);
            }
            TextEdit::Insert(i, b) => bytes.insert(i % (bytes.len() + 1), b),
            _ => {}
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

/// The text of `bases[spoiled.base]` with the edits made; a tree the TOML writer cannot
/// write goes on as the original text (then only the text damage applies).
pub fn spoil(bases: &[String], spoiled: &Spoiled) -> String {
    let original = &bases[spoiled.base % bases.len()];
    let mut root: Value = toml::from_str(original).expect("shipped files parse");
    for (index, edit) in &spoiled.edits {
        let mut all = Vec::new();
        paths(&root, &mut Vec::new(), &mut all);
        apply(&mut root, &all[index % all.len()], edit);
    }
    let text = toml::to_string(&root).unwrap_or_else(|_| original.clone());
    damage(text, &spoiled.text)
}

/// The shipped files of `config/<folder>`, and `extra`.
pub fn shipped(folder: &str, extra: &[&str]) -> Vec<String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../config")
        .join(folder);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut texts: Vec<String> = files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    texts.extend(extra.iter().map(|s| s.to_string()));
    texts
}
