//! Finding the line an error is on.

/// The 1-based line of byte `offset` in `text`.
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The line of the first `name="NAME"` (or `name='NAME'`) attribute in an XML text.
pub(crate) fn line_of_xml_name(text: &str, name: &str) -> Option<usize> {
    let mut best: Option<usize> = None;
    for quote in ['"', '\''] {
        let needle = format!("name={quote}{name}{quote}");
        if let Some(offset) = text.find(&needle) {
            best = Some(best.map_or(offset, |b| b.min(offset)));
        }
    }
    best.map(|offset| line_of_offset(text, offset))
}

/// The line of the first `name="NAME"` attribute of an element `<TAG`, so that a link and a
/// joint of the same name are told apart.
pub(crate) fn line_of_xml_element(text: &str, tag: &str, name: &str) -> Option<usize> {
    let open = format!("<{tag}");
    let mut from = 0;
    while let Some(found) = text[from..].find(&open) {
        let start = from + found;
        let rest = &text[start + open.len()..];
        let end = rest
            .find('>')
            .map_or(text.len(), |e| start + open.len() + e);
        let element = &text[start..end];
        let boundary = rest.starts_with(|c: char| c.is_whitespace());
        if boundary
            && (element.contains(&format!("name=\"{name}\""))
                || element.contains(&format!("name='{name}'")))
        {
            return Some(line_of_offset(text, start));
        }
        from = start + open.len();
    }
    line_of_xml_name(text, name)
}

/// The line of `key = …` inside the TOML table `[section]` (`""` for the top level, before any
/// table header).
pub(crate) fn line_of_toml_key(text: &str, section: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    for (index, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if let Some(header) = line.strip_prefix('[') {
            let header = header.split(']').next().unwrap_or("");
            current = header.chars().filter(|c| !c.is_whitespace()).collect();
            if key.is_empty() && current == section {
                return Some(index + 1);
            }
            continue;
        }
        if current == section
            && !key.is_empty()
            && let Some(rest) = line.strip_prefix(key)
            && rest.trim_start().starts_with('=')
        {
            return Some(index + 1);
        }
    }
    None
}

/// A parser's message on one line.
pub(crate) fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_lines() {
        let xml = "<robot>\n<link name=\"a\"/>\n<joint name='a'>\n</joint>";
        assert_eq!(line_of_xml_name(xml, "a"), Some(2));
        assert_eq!(line_of_xml_element(xml, "joint", "a"), Some(3));
        assert_eq!(line_of_xml_element(xml, "link", "a"), Some(2));
        assert_eq!(line_of_xml_name(xml, "b"), None);
        let toml = "x = 1\n[stand]\nheight_m = 2\n[ posture ]\nheight_m = 3\n";
        assert_eq!(line_of_toml_key(toml, "", "x"), Some(1));
        assert_eq!(line_of_toml_key(toml, "stand", "height_m"), Some(3));
        assert_eq!(line_of_toml_key(toml, "posture", "height_m"), Some(5));
        assert_eq!(line_of_toml_key(toml, "posture", ""), Some(4));
        assert_eq!(line_of_toml_key(toml, "gait", "x"), None);
        assert_eq!(one_line("a\n\n  b \n"), "a; b");
    }
}
