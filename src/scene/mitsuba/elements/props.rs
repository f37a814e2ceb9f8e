//! Reading an element's parameters: [`Props`] finds them by name, converts them
//! (numbers, booleans, strings, vectors, transforms) with errors at their position, and
//! records which were read so that the rest can be reported as unused.

use std::cell::Cell;
use std::collections::HashMap;
use std::rc::Rc;

use glam::DVec3;

use super::super::parser::{Node, PROPERTY_TAGS};
use super::super::transform::Transform;
use super::checks::{fits_f32, NOT_FINITE};
use crate::error::{quote, Result};

/// The parameters and nested objects of one element, with the record of what was read.
pub(super) struct Props<'n> {
    pub(super) owner: &'n Node,
    pub(super) params: Vec<&'n Node>,
    pub(super) used: Vec<Cell<bool>>,
    pub(super) objects: Vec<&'n Rc<Node>>,
    pub(super) objects_used: Vec<Cell<bool>>,
}

/// Splits a list of numbers (separated by white space, commas or semicolons).
pub(super) fn tokens(s: &str) -> Vec<&str> {
    s.split(|c: char| c.is_whitespace() || c == ',' || c == ';')
        .filter(|t| !t.is_empty())
        .collect()
}

/// Parses a number that is finite in single precision (`1e39` is refused like `inf`);
/// `node` names the element in the error.
pub(super) fn number(s: &str, node: &Node) -> Result<f64> {
    match s.trim().parse::<f64>() {
        Ok(x) if fits_f32(x) => Ok(x),
        _ => Err(node.error(format!("'{}' {NOT_FINITE}", quote(s)))),
    }
}

pub(super) fn numbers(s: &str, node: &Node) -> Result<Vec<f64>> {
    tokens(s).into_iter().map(|t| number(t, node)).collect()
}

/// A 3-vector from `value` (1 or 3 numbers) or `x`, `y`, `z` attributes (default `d`).
pub(super) fn xyz(node: &Node, d: f64) -> Result<DVec3> {
    if let Some(v) = node.attr("value") {
        if node.attr("x").is_some() || node.attr("y").is_some() || node.attr("z").is_some() {
            return Err(node.error("cannot mix 'value' with 'x', 'y', 'z'"));
        }
        return match numbers(v, node)?.as_slice() {
            [a] => Ok(DVec3::splat(*a)),
            [a, b, c] => Ok(DVec3::new(*a, *b, *c)),
            _ => Err(node.error(format!(
                "'value' must have 1 or 3 numbers, not \"{}\"",
                quote(v)
            ))),
        };
    }
    let c = |n: &str| node.attr(n).map(|v| number(v, node)).unwrap_or(Ok(d));
    Ok(DVec3::new(c("x")?, c("y")?, c("z")?))
}

/// A 3-vector attribute with exactly 3 numbers.
pub(super) fn vec3_attr(node: &Node, name: &str) -> Result<DVec3> {
    let v = node.attr(name).unwrap_or("");
    match numbers(v, node)?.as_slice() {
        [a, b, c] => Ok(DVec3::new(*a, *b, *c)),
        _ => Err(node.error(format!(
            "'{name}' must have 3 numbers, not \"{}\"",
            quote(v)
        ))),
    }
}

/// The transform a `<transform>` element describes (operations applied in order).
pub fn transform_of(node: &Node) -> Result<Transform> {
    let mut t = Transform::IDENTITY;
    for op in &node.children {
        let m = match op.tag.as_str() {
            "translate" => Transform::translate(xyz(op, 0.0)?),
            "scale" => Transform::scale(xyz(op, 1.0)?),
            "rotate" => {
                let axis = xyz(op, 0.0)?;
                let angle = number(op.attr("angle").unwrap_or(""), op)?;
                Transform::rotate(axis, angle)
                    .ok_or_else(|| op.error("the rotation axis must not be zero"))?
            }
            "matrix" => {
                let v = numbers(op.attr("value").unwrap_or(""), op)?;
                match v.len() {
                    16 => Transform::from_rows(&v.try_into().unwrap_or([0.0; 16])),
                    9 => Transform::from_rows3(&v.try_into().unwrap_or([0.0; 9])),
                    n => return Err(op.error(format!("expected 16 or 9 numbers, found {n}"))),
                }
            }
            "lookat" => {
                let origin = vec3_attr(op, "origin")?;
                let target = vec3_attr(op, "target")?;
                let up = match op.attr("up") {
                    Some(_) => vec3_attr(op, "up")?,
                    None => DVec3::ZERO,
                };
                Transform::look_at(origin, target, up).ok_or_else(|| {
                    op.error("invalid lookat transformation (origin = target, or up parallel to the view)")
                })?
            }
            _ => return Err(op.error("not a transform operation")),
        };
        t = t.then(m);
    }
    if !t.m.to_cols_array().iter().all(|&x| fits_f32(x)) {
        return Err(
            node.error("the transform is not finite in single precision (an entry beyond 3.4e38)")
        );
    }
    Ok(t)
}

impl<'n> Props<'n> {
    pub(super) fn new(owner: &'n Node) -> Result<Props<'n>> {
        let mut params: Vec<&Node> = Vec::new();
        let mut objects = Vec::new();
        // Names seen so far, for the check of repeated parameters in linear time.
        let mut names: HashMap<&str, &Node> = HashMap::new();
        for ch in &owner.children {
            if PROPERTY_TAGS.contains(&ch.tag.as_str()) {
                let name = ch.attr("name").unwrap_or("");
                if let Some(prev) = names.insert(name, ch) {
                    return Err(ch.error(format!(
                        "parameter '{}' of {} is given twice (first at {})",
                        quote(name),
                        owner.describe(),
                        prev.loc
                    )));
                }
                params.push(ch);
            } else {
                objects.push(ch);
            }
        }
        Ok(Props {
            owner,
            used: params.iter().map(|_| Cell::new(false)).collect(),
            params,
            objects_used: objects.iter().map(|_| Cell::new(false)).collect(),
            objects,
        })
    }

    pub(super) fn find(&self, name: &str) -> Option<&'n Node> {
        let i = self
            .params
            .iter()
            .position(|p| p.attr("name") == Some(name))?;
        self.used[i].set(true);
        Some(self.params[i])
    }

    pub(super) fn has(&self, name: &str) -> bool {
        self.params.iter().any(|p| p.attr("name") == Some(name))
            || self.objects.iter().any(|o| o.attr("name") == Some(name))
    }

    /// Marks parameters as read that Weld accepts but does not need.
    pub(super) fn consume(&self, names: &[&str]) {
        for n in names {
            self.find(n);
        }
    }

    pub(super) fn wrong_type(&self, p: &Node, expected: &str) -> crate::Error {
        p.loc.error(format!(
            "parameter '{}' of {} must be {expected}, not <{}>",
            quote(p.attr("name").unwrap_or("")),
            self.owner.describe(),
            p.tag
        ))
    }

    pub(super) fn float(&self, name: &str) -> Result<Option<f64>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match p.tag.as_str() {
            "float" | "integer" => number(p.attr("value").unwrap_or(""), p).map(Some),
            _ => Err(self.wrong_type(p, "a <float>")),
        }
    }

    pub(super) fn int(&self, name: &str) -> Result<Option<i64>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "integer" {
            return Err(self.wrong_type(p, "an <integer>"));
        }
        let v = p.attr("value").unwrap_or("");
        v.trim()
            .parse::<i64>()
            .map(Some)
            .map_err(|_| p.error(format!("'{}' is not an integer", quote(v))))
    }

    pub(super) fn boolean(&self, name: &str) -> Result<Option<bool>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "boolean" {
            return Err(self.wrong_type(p, "a <boolean>"));
        }
        let v = p.attr("value").unwrap_or("");
        match v.trim().to_ascii_lowercase().as_str() {
            "true" => Ok(Some(true)),
            "false" => Ok(Some(false)),
            _ => Err(p.error(format!("'{}' is not a boolean (true or false)", quote(v)))),
        }
    }

    pub(super) fn string(&self, name: &str) -> Result<Option<(&'n str, &'n Node)>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "string" {
            return Err(self.wrong_type(p, "a <string>"));
        }
        Ok(Some((p.attr("value").unwrap_or(""), p)))
    }

    pub(super) fn vector(&self, name: &str) -> Result<Option<DVec3>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        match p.tag.as_str() {
            "point" | "vector" => xyz(p, 0.0).map(Some),
            _ => Err(self.wrong_type(p, "a <point> or <vector>")),
        }
    }

    pub(super) fn transform(&self, name: &str) -> Result<Option<Transform>> {
        let Some(p) = self.find(name) else {
            return Ok(None);
        };
        if p.tag != "transform" {
            return Err(self.wrong_type(p, "a <transform>"));
        }
        transform_of(p).map(Some)
    }
}
