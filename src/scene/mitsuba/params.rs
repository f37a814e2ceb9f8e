//! The parameters of a scene file (`-D name=value` and `<default>`) and the lookup that
//! `$name` substitution needs: the longest parameter name that starts the text after a
//! `$`. Names are kept in a byte trie, so one lookup costs at most the length of the
//! text up to the next `$` (names never contain `$`), whatever the number of parameters;
//! a scan of every parameter at every `$` would make substitution quadratic.

use std::collections::HashMap;

/// One parameter.
pub struct Param {
    pub name: String,
    pub value: String,
    /// Some `$name` referred to it.
    pub used: bool,
    pub from_command_line: bool,
}

/// The parameters, in the order given, with the trie of their names.
pub struct Params {
    list: Vec<Param>,
    /// Trie edges: (node, byte) -> node; node 0 is the root.
    edges: HashMap<(u32, u8), u32>,
    /// Per trie node: the parameter whose name ends there.
    ends: Vec<Option<usize>>,
}

impl Params {
    /// The command line's parameters; of two with one name the later wins.
    pub fn new(defines: &[(String, String)]) -> Params {
        let mut p = Params {
            list: Vec::new(),
            edges: HashMap::new(),
            ends: vec![None],
        };
        for (name, value) in defines {
            p.insert(name, value, true);
        }
        p
    }

    /// Adds a `<default>` unless a parameter of that name exists (the first wins, and the
    /// command line wins over every default).
    pub fn add_default(&mut self, name: &str, value: &str) {
        let node = self.node_of(name);
        if self.ends[node].is_none() {
            self.insert(name, value, false);
        }
    }

    /// The parameter with the longest name that `text` starts with, marked used.
    pub fn longest_prefix(&mut self, text: &str) -> Option<&Param> {
        let mut node = 0u32;
        let mut best = None;
        for &b in text.as_bytes() {
            if b == b'$' {
                break;
            }
            match self.edges.get(&(node, b)) {
                Some(&n) => node = n,
                None => break,
            }
            if let Some(i) = self.ends[node as usize] {
                best = Some(i);
            }
        }
        let p = &mut self.list[best?];
        p.used = true;
        Some(p)
    }

    /// Every parameter, in the order given.
    pub fn iter(&self) -> impl Iterator<Item = &Param> {
        self.list.iter()
    }

    /// The trie node of `name`, created with its path.
    fn node_of(&mut self, name: &str) -> usize {
        let mut node = 0u32;
        for &b in name.as_bytes() {
            let next = self.ends.len() as u32;
            node = *self.edges.entry((node, b)).or_insert(next);
            if node == next {
                self.ends.push(None);
            }
        }
        node as usize
    }

    fn insert(&mut self, name: &str, value: &str, from_command_line: bool) {
        let node = self.node_of(name);
        self.ends[node] = Some(self.list.len());
        self.list.push(Param {
            name: name.to_string(),
            value: value.to_string(),
            used: false,
            from_command_line,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_longest_name_wins_and_the_first_default() {
        let mut p = Params::new(&[("ab".into(), "cli".into())]);
        p.add_default("a", "1");
        p.add_default("ab", "2");
        p.add_default("a", "9");
        p.add_default("abcd", "4");
        assert_eq!(
            p.longest_prefix("abc").map(|p| p.value.as_str()),
            Some("cli")
        );
        assert_eq!(p.longest_prefix("a$b").map(|p| p.value.as_str()), Some("1"));
        assert_eq!(
            p.longest_prefix("abcde").map(|p| p.value.as_str()),
            Some("4")
        );
        assert!(p.longest_prefix("b").is_none());
        assert!(p.longest_prefix("").is_none());
        let used: Vec<bool> = p.iter().map(|p| p.used).collect();
        assert_eq!(used, [true, true, true]);
    }

    #[test]
    fn many_parameters_cost_linear_time() {
        let mut p = Params::new(&[]);
        let t = std::time::Instant::now();
        for i in 0..200_000 {
            p.add_default(&format!("r{i}"), "x");
        }
        for i in 0..200_000 {
            assert!(p.longest_prefix(&format!("r{i}")).is_some());
        }
        assert!(t.elapsed() < std::time::Duration::from_secs(10));
    }
}
