//! ASCII-art masks for the tests: `#` set, `.` clear, one row a line.
use std::string::String;
use std::vec::Vec;

/// `(width, height, data)` with 1 for `#`.
pub fn parse(art: &str) -> (u32, u32, Vec<u8>) {
    let rows: Vec<&str> = art
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let width = rows.first().map_or(0, |r| r.len()) as u32;
    let data = rows
        .iter()
        .flat_map(|r| r.bytes().map(|b| (b == b'#') as u8))
        .collect();
    (width, rows.len() as u32, data)
}

/// The mask as ASCII art, rows joined by newlines.
pub fn draw(width: u32, data: &[u8]) -> String {
    data.chunks(width as usize)
        .map(|row| {
            row.iter()
                .map(|v| if *v != 0 { '#' } else { '.' })
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("\n")
}
