//! Reading APT CL data back: a minimal reader of the CUTTER and GOTO statements, enough to check what
//! [`write_apt`](super::write_apt) writes.

use crate::geom::DVec3;

/// What [`read_apt`] returns: the CUTTER values and the GOTO positions (point, tool axis).
pub type AptData = (Vec<f64>, Vec<(DVec3, DVec3)>);

/// "line N" or "lines N-M".
fn lines_label(first: usize, last: usize) -> String {
    if first == last {
        format!("line {first}")
    } else {
        format!("lines {first}-{last}")
    }
}

fn parse_numbers(args: &str, at: &str, keyword: &str) -> Result<Vec<f64>, String> {
    args.split(',')
        .map(|a| {
            let a = a.trim();
            match a.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ if a.is_empty() => Err(format!("{at}: {keyword} has an empty value")),
                _ => Err(format!("{at}: {keyword} has \"{a}\" where a finite number belongs")),
            }
        })
        .collect()
}

/// A minimal APT CL data reader: the CUTTER values (empty without a CUTTER statement) and the GOTO positions
/// (point, tool axis as written; a 3-number GOTO keeps the last axis, +z at first). Handles `$$` comments (to
/// the end of the line), `$` continuations (the rest of the line after a single `$` is ignored and the
/// statement goes on on the next non-blank, non-comment line), blank lines and keywords in any case; other
/// statements are skipped and everything after `FINI` is ignored. Errors, with the line (or lines) of the
/// statement: a GOTO without 3 or 6 numbers, a value that is not a finite number, a second, different CUTTER,
/// a statement continued past the end, and a missing FINI (a truncated file).
pub fn read_apt(text: &str) -> Result<AptData, String> {
    let mut cutter: Option<(usize, Vec<f64>)> = None;
    let mut gotos = Vec::new();
    let mut axis = DVec3::Z;
    let mut statement = String::new();
    let mut first_line = 0;
    let mut fini = false;
    for (index, raw) in text.lines().enumerate() {
        let number = index + 1;
        let (content, continued) = match raw.find('$') {
            Some(i) if raw[i + 1..].starts_with('$') => (&raw[..i], false),
            Some(i) => (&raw[..i], true),
            None => (raw, false),
        };
        let content = content.trim();
        if content.is_empty() {
            continue;
        }
        if statement.is_empty() {
            first_line = number;
        }
        statement.push_str(content);
        if continued {
            continue;
        }
        let at = lines_label(first_line, number);
        let (keyword, args) = match statement.split_once('/') {
            Some((k, a)) => (k, a),
            None => (statement.as_str(), ""),
        };
        let keyword = keyword.trim().to_ascii_uppercase();
        match keyword.as_str() {
            "FINI" => {
                fini = true;
                statement.clear();
                break;
            }
            "CUTTER" => {
                let values = parse_numbers(args, &at, "CUTTER")?;
                match &cutter {
                    Some((line, old)) if *old != values => {
                        return Err(format!(
                            "{at}: a second CUTTER, different from the one on line {line}: this reader handles one tool"
                        ))
                    }
                    Some(_) => {}
                    None => cutter = Some((first_line, values)),
                }
            }
            "GOTO" => {
                let v = parse_numbers(args, &at, "GOTO")?;
                let point = match v.len() {
                    3 | 6 => DVec3::new(v[0], v[1], v[2]),
                    n => {
                        return Err(format!(
                            "{at}: GOTO needs 3 or 6 numbers (x,y,z or x,y,z,i,j,k), found {n}"
                        ))
                    }
                };
                if v.len() == 6 {
                    axis = DVec3::new(v[3], v[4], v[5]);
                }
                gotos.push((point, axis));
            }
            _ => {}
        }
        statement.clear();
    }
    if !statement.is_empty() {
        return Err(format!(
            "line {first_line}: the statement is continued ($) past the end of the file"
        ));
    }
    if !fini {
        return Err("no FINI statement: the file is incomplete".into());
    }
    Ok((cutter.map(|c| c.1).unwrap_or_default(), gotos))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reader_handles_comments_continuations_and_case() {
        let text = "\
$$ a comment line
partno/ANY TEXT, $ even with a dollar
    more part name

MultAx/On
cutter/ 6.0, 0, 3, 0, 0, 10, $
   $$ a comment inside the continuation
   20 $$ and after it
goto/1, 2, 3 $$ three numbers keep the axis
GoTo/ 4, 5, $
  6, 0, $ ignored text after a single dollar

  1, 0
GOTO/7,8,9
FEDRAT/100, MMPM
Fini
GOTO/not, even, read
";
        let (cutter, gotos) = read_apt(text).unwrap();
        assert_eq!(cutter, vec![6.0, 0.0, 3.0, 0.0, 0.0, 10.0, 20.0]);
        assert_eq!(
            gotos,
            vec![
                (DVec3::new(1.0, 2.0, 3.0), DVec3::Z),
                (DVec3::new(4.0, 5.0, 6.0), DVec3::Y),
                (DVec3::new(7.0, 8.0, 9.0), DVec3::Y),
            ]
        );
        // Windows line ends, no CUTTER.
        let (cutter, gotos) = read_apt("GOTO/1,2,3,0,0,1\r\nFINI\r\n").unwrap();
        assert!(cutter.is_empty());
        assert_eq!(gotos.len(), 1);
    }

    #[test]
    fn reader_errors_name_their_lines() {
        let cases = [
            ("MULTAX/ON\nGOTO/1, 2\nFINI\n", "line 2:", "found 2"),
            ("MULTAX/ON\n\nGOTO/1, 2, x, 0, 0, 1\nFINI\n", "line 3:", "\"x\""),
            ("GOTO/1, 2, 3, $\n\n0, 0\nFINI\n", "lines 1-3:", "found 5"),
            ("GOTO/1, 2, , 0, 0, 1\nFINI\n", "line 1:", "empty value"),
            ("GOTO/1, 2, inf, 0, 0, 1\nFINI\n", "line 1:", "finite number"),
            ("GOTO/1, 2, 3, 4, 5, 6, 7\nFINI\n", "line 1:", "found 7"),
            ("CUTTER/6, 0\nCUTTER/6, 1\nFINI\n", "line 2:", "line 1"),
            ("CUTTER/6, 0, $\nCUTTER/6\n", "lines 1-2:", "CUTTER"),
            ("GOTO/1, 2, 3\nGOTO/4, $\n", "line 2:", "past the end"),
            ("GOTO/1, 2, 3\n", "no FINI", "incomplete"),
        ];
        for (text, at, what) in cases {
            let e = read_apt(text).unwrap_err();
            assert!(e.starts_with(at) && e.contains(what), "{text:?}: {e}");
        }
        // The same CUTTER again is fine.
        assert!(read_apt("CUTTER/6, 0\ncutter/6,0\nFINI").is_ok());
    }
}
