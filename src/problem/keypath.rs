//! Dotted key paths, the one grammar for naming a place in a problem file:
//! `vehicle.stages[1].dry_mass_kg`, `phases.kick.steering.angle_deg`, `phases[kick].start`.
//! A key applied to an array (`.kick` or `[kick]`) selects the element whose `name` is that key;
//! `[i]` selects element `i`.

use std::fmt;
use std::ops::Range;
use toml::de::{DeTable, DeValue};

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Part {
    Key(String),
    Index(usize),
}

#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct KeyPath(pub Vec<Part>);

impl KeyPath {
    /// Parse a path; `None` when it is empty or malformed (an empty key, an unclosed bracket).
    pub fn parse(path: &str) -> Option<KeyPath> {
        let mut segs = Vec::new();
        for part in path.split('.') {
            let (head, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
            if head.is_empty() && (segs.is_empty() || rest.is_empty()) {
                return None;
            }
            if !head.is_empty() {
                segs.push(Part::Key(head.to_string()));
            }
            while !rest.is_empty() {
                let inner = rest.strip_prefix('[')?;
                let end = inner.find(']')?;
                let sel = inner[..end].trim();
                if sel.is_empty() {
                    return None;
                }
                segs.push(match sel.parse() {
                    Ok(i) => Part::Index(i),
                    Err(_) => Part::Key(sel.to_string()),
                });
                rest = &inner[end + 1..];
            }
        }
        Some(KeyPath(segs))
    }

    pub fn parts(&self) -> &[Part] {
        &self.0
    }

    pub fn child(&self, key: &str) -> KeyPath {
        let mut p = self.clone();
        p.0.push(Part::Key(key.to_string()));
        p
    }

    pub fn index(&self, i: usize) -> KeyPath {
        let mut p = self.clone();
        p.0.push(Part::Index(i));
        p
    }

    /// The value at this path in a parsed file.
    pub fn lookup<'a>(&self, root: &'a toml::Value) -> Option<&'a toml::Value> {
        let mut v = root;
        for seg in &self.0 {
            v = match (seg, v) {
                (Part::Key(k), toml::Value::Table(t)) => t.get(k.as_str())?,
                (Part::Key(k), toml::Value::Array(a)) => a
                    .iter()
                    .find(|e| e.get("name").and_then(toml::Value::as_str) == Some(k.as_str()))?,
                (Part::Index(i), toml::Value::Array(a)) => a.get(*i)?,
                _ => return None,
            };
        }
        Some(v)
    }

    /// Source span of the deepest part of this path present in `source` (the whole file when
    /// not even the first key is there); `None` when the source is not TOML.
    pub fn span(&self, source: &str) -> Option<Range<usize>> {
        let root = DeTable::parse(source).ok()?;
        let mut span = root.span();
        let mut current: Option<&DeValue> = None;
        let mut table = Some(root.get_ref());
        for seg in &self.0 {
            let next = match (seg, table, current) {
                (Part::Key(k), Some(t), _) => t.get(k.as_str()),
                (Part::Key(k), _, Some(DeValue::Array(a))) => a.iter().find(|e| {
                    e.get_ref()
                        .as_table()
                        .and_then(|t| t.get("name"))
                        .and_then(|n| n.get_ref().as_str())
                        == Some(k.as_str())
                }),
                (Part::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
                _ => None,
            };
            let Some(v) = next else { break };
            span = v.span();
            current = Some(v.get_ref());
            table = v.get_ref().as_table();
        }
        Some(span)
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, seg) in self.0.iter().enumerate() {
            match seg {
                Part::Key(k) if i == 0 => write!(f, "{k}")?,
                Part::Key(k) => write!(f, ".{k}")?,
                Part::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// A TOML number as f64 (integers too).
pub fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_print_in_one_grammar() {
        let p = KeyPath::parse("phases[kick].steering.pitch_deg[3]").unwrap();
        assert_eq!(
            p.parts(),
            &[
                Part::Key("phases".into()),
                Part::Key("kick".into()),
                Part::Key("steering".into()),
                Part::Key("pitch_deg".into()),
                Part::Index(3)
            ]
        );
        assert_eq!(
            p,
            KeyPath::parse("phases.kick.steering.pitch_deg[3]").unwrap()
        );
        assert_eq!(p.to_string(), "phases.kick.steering.pitch_deg[3]");
        for bad in ["", ".a", "a..b", "a[", "a[]", "a[1", "[1]"] {
            assert!(KeyPath::parse(bad).is_none(), "{bad:?}");
        }
    }

    #[test]
    fn lookup_selects_named_array_elements() {
        let v: toml::Value = toml::from_str(
            "[[phases]]\nname = \"a\"\nx = 1\n[[phases]]\nname = \"kick\"\nsteering = { angle_deg = 3.0, t = [1.0, 2.0] }\n",
        )
        .unwrap();
        let at = |p: &str| KeyPath::parse(p).unwrap().lookup(&v).and_then(number);
        assert_eq!(at("phases.kick.steering.angle_deg"), Some(3.0));
        assert_eq!(at("phases[kick].steering.t[1]"), Some(2.0));
        assert_eq!(at("phases[0].x"), Some(1.0));
        assert_eq!(at("phases.none.x"), None);
    }

    #[test]
    fn spans_point_at_the_value() {
        let src = "[[phases]]\nname = \"a\"\n[[phases]]\nname = \"kick\"\nangle_deg = 3.0\n";
        let s = KeyPath::parse("phases.kick.angle_deg")
            .unwrap()
            .span(src)
            .unwrap();
        assert_eq!(&src[s], "3.0");
        let s = KeyPath::parse("phases[1].angle_deg")
            .unwrap()
            .span(src)
            .unwrap();
        assert_eq!(&src[s], "3.0");
    }
}
