//! Hourly wind records from weather files: EnergyPlus EPW and a plain CSV
//! `direction_deg,speed_m_s`. Errors name the line (1-based).

use crate::error::InputError;

/// One hourly record of a weather file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HourlyRecord {
    /// Where the wind comes from, degrees clockwise from north, [0, 360).
    pub direction_deg: f64,
    pub speed_m_s: f64,
}

/// The most records a file may hold (over a century of hours).
pub const MAX_RECORDS: usize = 1_000_000;
/// EPW header lines before the hourly data (LOCATION … DATA PERIODS).
pub const EPW_HEADER_LINES: usize = 8;
/// 1-based EPW fields of the wind direction and speed (at 10 m).
pub const EPW_DIRECTION_FIELD: usize = 21;
pub const EPW_SPEED_FIELD: usize = 22;
/// EPW's "missing" codes for direction (999) and speed (999); anything at
/// or above this is missing.
pub const EPW_MISSING: f64 = 999.0;
/// The CSV's header line.
pub const CSV_HEADER: &str = "direction_deg,speed_m_s";

/// Reads the wind of an EnergyPlus weather file (EPW): the first line
/// starts `LOCATION,`, data rows follow the 8 header lines and hold at
/// least 22 fields; field 21 is the direction, 22 the speed at 10 m.
/// Rows with a missing value (999 or 9999) are skipped.
pub fn parse_epw(text: &str) -> Result<Vec<HourlyRecord>, InputError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, first))
            if first
                .trim_start_matches('\u{feff}')
                .starts_with("LOCATION,") => {}
        _ => {
            return Err(InputError::new(
                "line 1",
                "not an EPW file: must start with LOCATION,",
            ));
        }
    }
    let mut out = Vec::new();
    for (i, line) in lines.skip(EPW_HEADER_LINES - 1) {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() < EPW_SPEED_FIELD {
            return Err(InputError::new(
                format!("line {n}"),
                format!(
                    "EPW data row has {} fields, needs at least {EPW_SPEED_FIELD}",
                    fields.len()
                ),
            ));
        }
        let direction = number(
            fields[EPW_DIRECTION_FIELD - 1],
            n,
            "wind direction (field 21)",
        )?;
        let speed = number(fields[EPW_SPEED_FIELD - 1], n, "wind speed (field 22)")?;
        if direction >= EPW_MISSING || speed >= EPW_MISSING {
            continue;
        }
        push(&mut out, direction, speed, n)?;
    }
    finish(out, "EPW")
}

/// Reads a CSV of hourly records: the header `direction_deg,speed_m_s`,
/// then one `direction,speed` per line; blank lines are skipped.
pub fn parse_hourly_csv(text: &str) -> Result<Vec<HourlyRecord>, InputError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim_start_matches('\u{feff}').trim() == CSV_HEADER => {}
        _ => {
            return Err(InputError::new(
                "line 1",
                format!("the header must be {CSV_HEADER}"),
            ));
        }
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        let n = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != 2 {
            return Err(InputError::new(
                format!("line {n}"),
                format!(
                    "expected 2 fields (direction_deg,speed_m_s), got {}",
                    fields.len()
                ),
            ));
        }
        let direction = number(fields[0], n, "direction_deg")?;
        let speed = number(fields[1], n, "speed_m_s")?;
        push(&mut out, direction, speed, n)?;
    }
    finish(out, "CSV")
}

fn number(field: &str, line: usize, what: &str) -> Result<f64, InputError> {
    match field.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(InputError::new(
            format!("line {line}"),
            format!("{what} {:?} is not a number", field.trim()),
        )),
    }
}

/// Checks one record's ranges (360° is north, read as 0°) and the count bound.
fn push(
    out: &mut Vec<HourlyRecord>,
    direction: f64,
    speed: f64,
    line: usize,
) -> Result<(), InputError> {
    let at = || format!("line {line}");
    if !(0.0..=360.0).contains(&direction) {
        return Err(InputError::new(
            at(),
            format!("direction {direction} is not in [0, 360]"),
        ));
    }
    if speed < 0.0 {
        return Err(InputError::new(at(), format!("speed {speed} is negative")));
    }
    if out.len() >= MAX_RECORDS {
        return Err(InputError::new(
            at(),
            format!("more than {MAX_RECORDS} records"),
        ));
    }
    out.push(HourlyRecord {
        direction_deg: direction % 360.0,
        speed_m_s: speed,
    });
    Ok(())
}

fn finish(out: Vec<HourlyRecord>, what: &str) -> Result<Vec<HourlyRecord>, InputError> {
    if out.is_empty() {
        return Err(InputError::new(
            "file",
            format!("the {what} file holds no wind records"),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An EPW data row with the given direction and speed in fields 21, 22.
    pub(crate) fn epw_row(direction: &str, speed: &str) -> String {
        let mut f: Vec<String> = (1..=35).map(|k| k.to_string()).collect();
        f[EPW_DIRECTION_FIELD - 1] = direction.to_string();
        f[EPW_SPEED_FIELD - 1] = speed.to_string();
        f.join(",")
    }

    fn epw(rows: &[String]) -> String {
        let mut s = String::from("LOCATION,Somewhere,,NLD,SRC,062400,52.3,4.77,1.0,-3.0\n");
        for h in [
            "DESIGN CONDITIONS,0",
            "TYPICAL/EXTREME PERIODS,0",
            "GROUND TEMPERATURES,0",
            "HOLIDAYS/DAYLIGHT SAVINGS,No,0,0,0",
            "COMMENTS 1,x",
            "COMMENTS 2,y",
            "DATA PERIODS,1,1,Data,Sunday, 1/ 1,12/31",
        ] {
            s.push_str(h);
            s.push('\n');
        }
        for r in rows {
            s.push_str(r);
            s.push('\n');
        }
        s
    }

    #[test]
    fn epw_reads_fields_21_and_22_and_skips_missing() {
        let text = epw(&[
            epw_row("270", "5.5"),
            epw_row("999", "3.0"),
            epw_row("360", "9999"),
            epw_row("360", "2.0"),
        ]);
        let r = parse_epw(&text).unwrap();
        assert_eq!(
            r,
            vec![
                HourlyRecord {
                    direction_deg: 270.0,
                    speed_m_s: 5.5
                },
                HourlyRecord {
                    direction_deg: 0.0,
                    speed_m_s: 2.0
                },
            ]
        );
    }

    #[test]
    fn a_bad_epw_names_its_line() {
        let e = parse_epw("direction_deg,speed_m_s\n10,2\n").unwrap_err();
        assert_eq!(e.at, "line 1");
        let e = parse_epw(&epw(&[epw_row("270", "5.5"), "1,2,3".into()])).unwrap_err();
        assert_eq!(e.at, "line 10", "{e}");
        let e = parse_epw(&epw(&[epw_row("west", "5.5")])).unwrap_err();
        assert_eq!(e.at, "line 9", "{e}");
        assert!(e.message.contains("field 21"), "{e}");
        let e = parse_epw(&epw(&[epw_row("400", "5.5")])).unwrap_err();
        assert_eq!(e.at, "line 9", "{e}");
        assert_eq!(parse_epw(&epw(&[])).unwrap_err().at, "file");
    }

    #[test]
    fn csv_reads_records_and_names_bad_lines() {
        let r = parse_hourly_csv("direction_deg,speed_m_s\n90,4.5\n\n180.5,0\n").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(
            r[1],
            HourlyRecord {
                direction_deg: 180.5,
                speed_m_s: 0.0
            }
        );
        assert_eq!(
            parse_hourly_csv("dir,speed\n1,2\n").unwrap_err().at,
            "line 1"
        );
        let e = parse_hourly_csv("direction_deg,speed_m_s\n90,4.5\n90,-1\n").unwrap_err();
        assert_eq!(e.at, "line 3");
        let e = parse_hourly_csv("direction_deg,speed_m_s\n90,4.5,7\n").unwrap_err();
        assert_eq!(e.at, "line 2");
        let e = parse_hourly_csv("direction_deg,speed_m_s\nnan,4\n").unwrap_err();
        assert_eq!(e.at, "line 2");
    }
}
