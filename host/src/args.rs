//! Parsers of command-line values shared by the argument types of several
//! subcommands. It sits below both [`crate::cli`] and the library modules
//! whose arguments use it ([`crate::dataset`]), so neither imports the other.

/// A `WxH` size argument, 16 to 8192 pixels each way.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| format!("size must be WxH, not {text:?}"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (16..=8192).contains(v))
    };
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!(
            "size must be WxH with 16 ≤ W, H ≤ 8192, not {text:?}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_size;

    #[test]
    fn sizes_parse_and_bad_ones_say_why() {
        assert_eq!(parse_size("416x320"), Ok((416, 320)));
        assert_eq!(parse_size("640X480"), Ok((640, 480)));
        assert_eq!(parse_size("320×240"), Ok((320, 240)));
        assert!(parse_size("416").unwrap_err().contains("WxH"));
        assert!(parse_size("8x320").unwrap_err().contains("16"));
        assert!(parse_size("416x9000").unwrap_err().contains("8192"));
        assert!(parse_size("ax320").is_err());
    }
}
