//! Radial profiles and R-z maps of any column or expression over columns,
//! azimuthally averaged with standard errors (`discdiag profile`).
//!
//! An expression combines numbers, columns and functions with `+ - * / ^`
//! and parentheses. Columns are the snapshot's (`x y z vx vy vz m h rho ax
//! ay az`), the cylindrical ones about the centre (`R theta zc vR vtheta`)
//! and derived ones: `vphi` (= `vtheta`), `r` (spherical radius), `v` (speed), `cs` (EOS sound
//! speed, Eq. 12), `H` (analytic scale height, Eq. 13), `vK` (Keplerian
//! speed) and `Omega` (Keplerian angular velocity). Functions: `sqrt`,
//! `abs`, `ln`, `log10`, `exp`. Examples: `rho`, `h/H`, `vz^2`,
//! `vtheta - vK`.

use polars::prelude::{Expr, col, lit};
use serde::Serialize;

use crate::error::{Error, Result, shown_to};
use crate::global::disc::{Disc, cs_expr};
use crate::global::table::{Diagnostic, Table};
use crate::global::vrmap::map_height;
use crate::grid::{self, Axis, Centre, RSpec, Weight};
use crate::meta::LocallyIsothermal;
use crate::snapshot::Snapshot;

/// A parsed quantity: the polars expression and the frame columns it needs.
#[derive(Clone, Debug)]
pub struct Quantity {
    /// The expression over a [`crate::grid::frame`].
    pub expr: Expr,
    /// Frame columns the expression reads.
    pub needs: Vec<&'static str>,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Id(String),
    Op(char),
}

fn lex(s: &str) -> Result<Vec<Tok>> {
    let bad = |what: String| Error::Diagnostic(format!("quantity `{}`: {what}", quoted(s)));
    let cs: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < cs.len() {
        let c = cs[i];
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_digit() || c == '.' {
            let st = i;
            while i < cs.len()
                && (cs[i].is_ascii_digit()
                    || cs[i] == '.'
                    || cs[i] == 'e'
                    || cs[i] == 'E'
                    || ((cs[i] == '-' || cs[i] == '+') && matches!(cs[i - 1], 'e' | 'E')))
            {
                i += 1;
            }
            let t: String = cs[st..i].iter().collect();
            out.push(Tok::Num(
                t.parse().map_err(|_| bad(format!("bad number `{t}`")))?,
            ));
        } else if c.is_alphabetic() || c == '_' {
            let st = i;
            while i < cs.len() && (cs[i].is_alphanumeric() || cs[i] == '_') {
                i += 1;
            }
            out.push(Tok::Id(cs[st..i].iter().collect()));
        } else if "+-*/^()".contains(c) {
            out.push(Tok::Op(c));
            i += 1;
        } else {
            return Err(bad(format!("unexpected character `{c}`")));
        }
    }
    Ok(out)
}

/// The most tokens an expression may have: far beyond any physical
/// quantity, and small enough that polars' optimiser handles the expression
/// tree in well under a second.
pub const MAX_TOKENS: usize = 256;

/// The deepest nesting of parentheses, function calls, signs and powers an
/// expression may have, so that the recursive parser never exhausts the
/// stack.
pub const MAX_DEPTH: usize = 32;

struct Parser<'a> {
    src: &'a str,
    toks: Vec<Tok>,
    pos: usize,
    depth: usize,
    disc: Disc,
    needs: Vec<&'static str>,
}

/// `src` as error messages quote it: whole when short, else its start.
fn quoted(src: &str) -> String {
    const SHOWN: usize = 40;
    if src.chars().count() <= SHOWN + 20 {
        src.to_string()
    } else {
        let head: String = src.chars().take(SHOWN).collect();
        format!("{head}... ({} characters)", src.chars().count())
    }
}

impl Parser<'_> {
    /// What an error of the expression names: the quantity, quoted.
    fn quantity(&self) -> String {
        format!("quantity `{}`", quoted(self.src))
    }

    fn err(&self, what: &str) -> Error {
        Error::Diagnostic(format!("{}: {what}", self.quantity()))
    }

    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos)
    }

    fn eat(&mut self, op: char) -> bool {
        if self.peek() == Some(&Tok::Op(op)) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn need(&mut self, c: &'static str) {
        if !self.needs.contains(&c) {
            self.needs.push(c);
        }
    }

    fn sum(&mut self) -> Result<Expr> {
        let mut e = self.product()?;
        loop {
            if self.eat('+') {
                e = e + self.product()?;
            } else if self.eat('-') {
                e = e - self.product()?;
            } else {
                return Ok(e);
            }
        }
    }

    fn product(&mut self) -> Result<Expr> {
        let mut e = self.unary()?;
        loop {
            if self.eat('*') {
                e = e * self.unary()?;
            } else if self.eat('/') {
                e = e / self.unary()?;
            } else {
                return Ok(e);
            }
        }
    }

    fn unary(&mut self) -> Result<Expr> {
        if self.eat('-') {
            let e = self.nested(Self::unary)?;
            Ok(lit(-1.0) * e)
        } else {
            self.power()
        }
    }

    /// Parses one nested level with `inner`, refusing to go deeper than
    /// [`MAX_DEPTH`], so that the recursive parser never exhausts the stack.
    fn nested(&mut self, inner: fn(&mut Self) -> Result<Expr>) -> Result<Expr> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err(&format!(
                "nested deeper than {MAX_DEPTH} levels (parentheses, functions, signs, powers)"
            )));
        }
        let e = inner(self)?;
        self.depth -= 1;
        Ok(e)
    }

    fn power(&mut self) -> Result<Expr> {
        let base = self.atom()?;
        if self.eat('^') {
            Ok(base.pow(self.nested(Self::unary)?))
        } else {
            Ok(base)
        }
    }

    fn eos(&self, name: &str) -> Result<LocallyIsothermal> {
        self.disc
            .require_eos(&format!("{}: `{name}`", self.quantity()))
    }

    fn atom(&mut self) -> Result<Expr> {
        match self.toks.get(self.pos).cloned() {
            Some(Tok::Num(v)) => {
                self.pos += 1;
                Ok(lit(v))
            }
            Some(Tok::Op('(')) => {
                self.pos += 1;
                let e = self.nested(Self::sum)?;
                if !self.eat(')') {
                    return Err(self.err("missing `)`"));
                }
                Ok(e)
            }
            Some(Tok::Id(id)) => {
                self.pos += 1;
                if self.eat('(') {
                    let a = self.nested(Self::sum)?;
                    if !self.eat(')') {
                        return Err(self.err("missing `)`"));
                    }
                    return match id.as_str() {
                        "sqrt" => Ok(a.sqrt()),
                        "abs" => Ok((a.clone() * a).sqrt()),
                        "ln" => Ok(a.log(lit(std::f64::consts::E))),
                        "log10" => Ok(a.log(lit(10.0))),
                        "exp" => Ok(a.exp()),
                        f => Err(self.err(&format!(
                            "unknown function `{f}` (known: sqrt, abs, ln, log10, exp)"
                        ))),
                    };
                }
                self.ident(&id)
            }
            Some(Tok::Op(c)) => Err(self.err(&format!("unexpected `{c}`"))),
            None => Err(self.err("unexpected end")),
        }
    }

    fn ident(&mut self, id: &str) -> Result<Expr> {
        if let Some(c) = grid::FRAME_COLUMNS.iter().find(|c| **c == id) {
            self.need(c);
            return Ok(col(*c));
        }
        match id {
            "r" => Ok((col("R") * col("R") + col("zc") * col("zc")).sqrt()),
            "v" => {
                for c in ["vx", "vy", "vz"] {
                    self.need(c);
                }
                Ok((col("vx") * col("vx") + col("vy") * col("vy") + col("vz") * col("vz")).sqrt())
            }
            "vphi" => self.ident("vtheta"),
            "cs" => Ok(cs_expr(self.eos(id)?)),
            "H" => Ok(self.disc.h_expr(self.eos(id)?)),
            "vK" => Ok(self.disc.v_kepler_expr()),
            "Omega" => Ok(self.disc.omega_expr()),
            _ => Err(self.err(&format!(
                "unknown column `{id}` (known: {}, vphi, r, v, cs, H, vK, Omega)",
                grid::FRAME_COLUMNS.join(" ")
            ))),
        }
    }
}

/// Parses a quantity expression (see the module docs) for `disc`: at most
/// [`MAX_TOKENS`] tokens, nested at most [`MAX_DEPTH`] deep.
pub fn parse(src: &str, disc: &Disc) -> Result<Quantity> {
    let mut p = Parser {
        src,
        toks: lex(src)?,
        pos: 0,
        depth: 0,
        disc: *disc,
        needs: Vec::new(),
    };
    if p.toks.is_empty() {
        return Err(p.err("empty"));
    }
    if p.toks.len() > MAX_TOKENS {
        return Err(p.err(&format!(
            "{} tokens, at most {MAX_TOKENS} allowed",
            p.toks.len()
        )));
    }
    let expr = p.sum()?;
    if p.pos != p.toks.len() {
        return Err(p.err("unexpected text after the expression"));
    }
    Ok(Quantity {
        expr,
        needs: p.needs,
    })
}

/// Parameters of [`profile`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// The quantity (an expression over columns).
    pub quantity: String,
    /// R-z map instead of a radial profile.
    pub map: bool,
    /// Weighting of the averages.
    pub weight: Weight,
    /// Radial bins.
    pub r: RSpec,
    /// z bins of a map.
    pub nz: usize,
    /// Half-height of a map, code units (`None`: `zmax_in_h` H(R_max)).
    pub zmax: Option<f64>,
    /// Half-height of a map in units of H(R_max).
    pub zmax_in_h: f64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            quantity: "rho".into(),
            map: false,
            weight: Weight::Mass,
            r: RSpec::over_disc(30, false),
            nz: 30,
            zmax: None,
            zmax_in_h: 3.0,
            eos: None,
        }
    }
}

/// One bin or cell of a profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct ProfileBin {
    /// Radial bin centre.
    pub R: f64,
    /// Vertical bin centre (maps only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z: Option<f64>,
    /// Weighted azimuthal mean.
    pub mean: f64,
    /// Its standard error.
    pub err: f64,
    /// Number of particles.
    pub n: u64,
}

/// A radial profile or an R-z map of a quantity.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Profile {
    /// The quantity as given.
    pub quantity: String,
    /// Bins (R-major for maps).
    pub bins: Vec<ProfileBin>,
    /// Map cells left out for holding fewer than 2 particles.
    pub skipped: usize,
}

/// The azimuthal average of `params.quantity` in R bins (every bin needs 2
/// particles) or, with `map`, in R-z cells (cells with fewer are counted in
/// `skipped` and left out).
pub fn profile(snap: &Snapshot, params: &Params) -> Result<Profile> {
    let origin = params.centre.resolve(snap)?;
    let disc = Disc::from_meta(&snap.meta, params.eos);
    let q = parse(&params.quantity, &disc)?;
    let lf = grid::frame(snap, origin, &q.needs)?;
    let r = params.r.axis(&lf)?;
    let z = if params.map {
        let zmax = map_height(&grid::Whole, &lf, r, &disc, params.zmax, params.zmax_in_h)?;
        Some(Axis::new(-zmax, zmax, params.nz, false)?)
    } else {
        None
    };
    let b = grid::bin(lf, r, z, &[("q", q.expr)], params.weight)?;
    let mut bins = Vec::new();
    let mut skipped = 0;
    match z {
        None => {
            for (i, c) in b.require(2)?.iter().enumerate() {
                bins.push(ProfileBin {
                    R: r.centre(i),
                    z: None,
                    mean: c.mean[0],
                    err: c.err[0],
                    n: c.n,
                });
            }
        }
        Some(za) => {
            for ir in 0..r.n {
                for iz in 0..za.n {
                    match b.cell(ir, iz) {
                        Some(c) if c.n >= 2 => bins.push(ProfileBin {
                            R: r.centre(ir),
                            z: Some(za.centre(iz)),
                            mean: c.mean[0],
                            err: c.err[0],
                            n: c.n,
                        }),
                        _ => skipped += 1,
                    }
                }
            }
        }
    }
    if let Some(b) = bins
        .iter()
        .find(|b| !(b.mean.is_finite() && b.err.is_finite()))
    {
        let what = if b.mean.is_finite() {
            format!(
                "the error of the mean of `{}` overflows at R = {} (mean {:e}): scale the expression down",
                params.quantity,
                shown_to(b.R, 4),
                b.mean
            )
        } else {
            format!(
                "the mean of `{}` is not finite at R = {}: check the expression (division by zero, log of a negative number, overflow?)",
                params.quantity,
                shown_to(b.R, 4)
            )
        };
        return Err(Error::Diagnostic(what));
    }
    Ok(Profile {
        quantity: params.quantity.clone(),
        bins,
        skipped,
    })
}

impl Diagnostic for Profile {
    fn table(&self) -> Table {
        let col = |f: fn(&ProfileBin) -> f64| self.bins.iter().map(f).collect::<Vec<_>>();
        let t = Table::default().f64("R", col(|b| b.R));
        let t = if self.bins.iter().any(|b| b.z.is_some()) {
            t.f64("z", col(|b| b.z.unwrap_or(f64::NAN)))
        } else {
            t
        };
        t.f64("mean", col(|b| b.mean))
            .f64("err", col(|b| b.err))
            .u64("n", self.bins.iter().map(|b| b.n).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meta::RadiusGeometry;

    #[test]
    fn expressions_parse_and_name_what_they_need() {
        let disc = Disc {
            g: 1.0,
            m_star: 1.0,
            eos: Some(
                LocallyIsothermal::unfloored(0.05, 0.75, RadiusGeometry::Cylindrical).unwrap(),
            ),
        };
        let q = parse("vtheta - vK", &disc).unwrap();
        assert_eq!(q.needs, ["vtheta"]);
        let q = parse("h/H + vz^2 * 2e-1", &disc).unwrap();
        assert_eq!(q.needs, ["h", "vz"]);
        assert!(parse("sqrt(abs(-rho))", &disc).is_ok());
        let e = parse("foo + 1", &disc).unwrap_err().to_string();
        assert!(
            e.starts_with("quantity `foo + 1`: unknown column `foo`"),
            "{e}"
        );
        assert!(parse("(R", &disc).is_err());
        assert!(parse("R R", &disc).is_err());
        let depth = |e: &str| e.contains(&format!("nested deeper than {MAX_DEPTH} levels"));
        let deep = [
            "(".repeat(5000) + "R" + &")".repeat(5000),
            "sqrt(".repeat(5000) + "R" + &")".repeat(5000),
            "-".repeat(5000) + "R",
            vec!["R"; 5000].join("^"),
        ];
        for src in &deep {
            let e = parse(src, &disc).unwrap_err().to_string();
            assert!(depth(&e) || e.contains("tokens, at most"), "{e}");
            assert!(
                e.len() < 200,
                "the message quotes the whole expression: {e}"
            );
        }
        let e = parse(&vec!["R"; 5000].join("+"), &disc)
            .unwrap_err()
            .to_string();
        assert!(e.contains("9999 tokens, at most 256 allowed"), "{e}");
        let within = "(".repeat(MAX_DEPTH) + "R" + &")".repeat(MAX_DEPTH);
        assert!(parse(&within, &disc).is_ok());
        let beyond = "(".repeat(MAX_DEPTH + 1) + "R" + &")".repeat(MAX_DEPTH + 1);
        assert!(depth(&parse(&beyond, &disc).unwrap_err().to_string()));
        assert!(parse(&vec!["R"; 100].join("+"), &disc).is_ok());
        let no_eos = Disc { eos: None, ..disc };
        let e = parse("cs/H", &no_eos).unwrap_err();
        assert_eq!(e.named_param(), Some(crate::Param::Eos));
        assert!(
            e.to_string()
                .starts_with("quantity `cs/H`: `cs` needs the sound speed"),
            "{e}"
        );
    }
}
