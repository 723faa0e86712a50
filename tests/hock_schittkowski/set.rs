//! The Hock-Schittkowski problems of `tests/data/hock_schittkowski.txt`: a
//! parser of the file's expressions, their evaluation with forward-mode dual
//! numbers (exact derivatives) and the exact KKT residual of a result.

use std::ops::{Add, Div, Mul, Neg, Sub};

use ascent::optimizer::nlp::{EvalError, Evaluation, Nlp};
use ascent::optimizer::sqp::SqpResult;

/// A value and its derivative along one direction.
#[derive(Clone, Copy, Debug)]
pub struct Dual {
    pub v: f64,
    pub d: f64,
}

impl Dual {
    fn constant(v: f64) -> Self {
        Dual { v, d: 0.0 }
    }
    fn chain(self, v: f64, dv: f64) -> Self {
        Dual { v, d: dv * self.d }
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn ln(self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sin(self) -> Self {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Self {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn pow(self, e: Dual) -> Self {
        if e.d == 0.0 && e.v.fract() == 0.0 && e.v.abs() < 64.0 {
            let k = e.v as i32;
            return self.chain(self.v.powi(k), e.v * self.v.powi(k - 1));
        }
        if e.d == 0.0 {
            return self.chain(self.v.powf(e.v), e.v * self.v.powf(e.v - 1.0));
        }
        (e * self.ln()).exp()
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: self.d + o.d,
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            d: self.d - o.d,
        }
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
        }
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual {
            v: self.v / o.v,
            d: (self.d * o.v - self.v * o.d) / (o.v * o.v),
        }
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            d: -self.d,
        }
    }
}

/// An expression of the data file.
#[derive(Debug)]
pub enum Expr {
    Num(f64),
    /// x_{k+1}.
    Var(usize),
    Neg(Box<Expr>),
    Bin(char, Box<Expr>, Box<Expr>),
    Call(String, Box<Expr>),
}

impl Expr {
    pub fn eval(&self, x: &[Dual]) -> Dual {
        match self {
            Expr::Num(v) => Dual::constant(*v),
            Expr::Var(k) => x[*k],
            Expr::Neg(a) => -a.eval(x),
            Expr::Bin(op, a, b) => {
                let (a, b) = (a.eval(x), b.eval(x));
                match op {
                    '+' => a + b,
                    '-' => a - b,
                    '*' => a * b,
                    '/' => a / b,
                    _ => a.pow(b),
                }
            }
            Expr::Call(f, a) => {
                let a = a.eval(x);
                match f.as_str() {
                    "exp" => a.exp(),
                    "log" => a.ln(),
                    "sin" => a.sin(),
                    "cos" => a.cos(),
                    _ => a.sqrt(),
                }
            }
        }
    }
}

/// Recursive-descent parser: sum := term (('+'|'-') term)*, term := unary
/// (('*'|'/') unary)*, unary := '-' unary | power, power := atom ('^' unary)?.
struct Parser<'a> {
    s: &'a [u8],
    i: usize,
    n: usize,
}

impl Parser<'_> {
    fn peek(&mut self) -> Option<u8> {
        while self.s.get(self.i) == Some(&b' ') {
            self.i += 1;
        }
        self.s.get(self.i).copied()
    }
    fn eat(&mut self, c: u8) -> bool {
        let hit = self.peek() == Some(c);
        self.i += usize::from(hit);
        hit
    }
    fn sum(&mut self) -> Result<Expr, String> {
        let mut e = self.term()?;
        while let Some(op @ (b'+' | b'-')) = self.peek() {
            self.i += 1;
            e = Expr::Bin(op as char, Box::new(e), Box::new(self.term()?));
        }
        Ok(e)
    }
    fn term(&mut self) -> Result<Expr, String> {
        let mut e = self.unary()?;
        while let Some(op @ (b'*' | b'/')) = self.peek() {
            self.i += 1;
            e = Expr::Bin(op as char, Box::new(e), Box::new(self.unary()?));
        }
        Ok(e)
    }
    fn unary(&mut self) -> Result<Expr, String> {
        if self.eat(b'-') {
            return Ok(Expr::Neg(Box::new(self.unary()?)));
        }
        let base = self.atom()?;
        if self.eat(b'^') {
            return Ok(Expr::Bin('^', Box::new(base), Box::new(self.unary()?)));
        }
        Ok(base)
    }
    fn atom(&mut self) -> Result<Expr, String> {
        if self.eat(b'(') {
            let e = self.sum()?;
            return if self.eat(b')') {
                Ok(e)
            } else {
                Err(format!("expected ')' at {}", self.i))
            };
        }
        let start = self.i;
        let c = self.peek().ok_or("unexpected end")?;
        if c.is_ascii_digit() || c == b'.' {
            while let Some(&c) = self.s.get(self.i) {
                let exp_sign = (c == b'-' || c == b'+') && matches!(self.s[self.i - 1], b'e');
                if !(c.is_ascii_digit() || c == b'.' || c == b'e' || exp_sign) {
                    break;
                }
                self.i += 1;
            }
            let text = std::str::from_utf8(&self.s[start..self.i]).unwrap();
            return text
                .parse()
                .map(Expr::Num)
                .map_err(|e| format!("{text}: {e}"));
        }
        while self
            .s
            .get(self.i)
            .is_some_and(|c| c.is_ascii_alphanumeric())
        {
            self.i += 1;
        }
        let word = std::str::from_utf8(&self.s[start..self.i])
            .unwrap()
            .to_string();
        match word.as_str() {
            "pi" => Ok(Expr::Num(std::f64::consts::PI)),
            "exp" | "log" | "sin" | "cos" | "sqrt" => {
                if !self.eat(b'(') {
                    return Err(format!("expected '(' after {word}"));
                }
                let a = self.sum()?;
                if !self.eat(b')') {
                    return Err(format!("expected ')' after the argument of {word}"));
                }
                Ok(Expr::Call(word, Box::new(a)))
            }
            w => match w.strip_prefix('x').and_then(|k| k.parse::<usize>().ok()) {
                Some(k) if (1..=self.n).contains(&k) => Ok(Expr::Var(k - 1)),
                _ => Err(format!("unknown name '{w}'")),
            },
        }
    }
}

pub fn parse(text: &str, n: usize) -> Result<Expr, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
        n,
    };
    let e = p.sum()?;
    match p.peek() {
        None => Ok(e),
        Some(c) => Err(format!("unexpected '{}' at {} in {text}", c as char, p.i)),
    }
}

/// A problem of the set: min f s.t. eq = 0, ineq <= 0, lower <= x <= upper.
pub struct HsProblem {
    pub name: String,
    pub f_star: f64,
    pub x0: Vec<f64>,
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub f: Expr,
    pub eq: Vec<Expr>,
    /// In the `<= 0` form.
    pub ineq: Vec<Expr>,
}

fn numbers(rest: &str) -> Result<Vec<f64>, String> {
    rest.split_whitespace()
        .map(|v| match v {
            "inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            v => v.parse().map_err(|e| format!("{v}: {e}")),
        })
        .collect()
}

/// Reads the data file's problems.
pub fn load(text: &str) -> Result<Vec<HsProblem>, String> {
    let mut out: Vec<HsProblem> = Vec::new();
    for (no, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let (key, rest) = line
            .split_once(' ')
            .ok_or(format!("line {}: no value", no + 1))?;
        let at = |e: String| format!("line {}: {e}", no + 1);
        if key == "problem" {
            let (name, f_star) = rest
                .split_once(' ')
                .ok_or(at("problem NAME FSTAR".into()))?;
            out.push(HsProblem {
                name: name.to_string(),
                f_star: f_star.parse().map_err(|e| at(format!("{e}")))?,
                x0: Vec::new(),
                lower: Vec::new(),
                upper: Vec::new(),
                f: Expr::Num(0.0),
                eq: Vec::new(),
                ineq: Vec::new(),
            });
            continue;
        }
        let p = out.last_mut().ok_or(at("no problem started".into()))?;
        let n = p.x0.len().max(p.lower.len());
        match key {
            "n" => {
                let n: usize = rest.parse().map_err(|e| at(format!("{e}")))?;
                p.lower = vec![f64::NEG_INFINITY; n];
                p.upper = vec![f64::INFINITY; n];
            }
            "x0" | "lower" | "upper" => {
                let v = numbers(rest).map_err(at)?;
                if v.len() != n {
                    return Err(at(format!(
                        "{key} has {} values for {n} variables",
                        v.len()
                    )));
                }
                *match key {
                    "x0" => &mut p.x0,
                    "lower" => &mut p.lower,
                    _ => &mut p.upper,
                } = v;
            }
            "f" => p.f = parse(rest, n).map_err(at)?,
            "eq" => p.eq.push(parse(rest, n).map_err(at)?),
            "le" => p.ineq.push(parse(rest, n).map_err(at)?),
            "ge" => p
                .ineq
                .push(Expr::Neg(Box::new(parse(rest, n).map_err(at)?))),
            k => return Err(at(format!("unknown key {k}"))),
        }
    }
    Ok(out)
}

impl HsProblem {
    /// Values of f, eq, ineq at x with derivatives along `dir`.
    fn duals(&self, x: &[f64], dir: Option<usize>) -> (Dual, Vec<Dual>, Vec<Dual>) {
        let xd: Vec<Dual> = x
            .iter()
            .enumerate()
            .map(|(i, &v)| Dual {
                v,
                d: f64::from(dir == Some(i)),
            })
            .collect();
        let all = |es: &[Expr]| es.iter().map(|e| e.eval(&xd)).collect::<Vec<_>>();
        (self.f.eval(&xd), all(&self.eq), all(&self.ineq))
    }

    /// Scaled exact KKT residuals at the result's x with its multipliers:
    /// (stationarity ||grad L||_inf / max(1, ||grad f||_inf), largest
    /// |lambda_i c_i| over constraints and bounds, most negative inequality or
    /// wrong-signed bound multiplier as a positive number).
    pub fn exact_kkt(&self, r: &SqpResult) -> (f64, f64, f64) {
        let n = self.x0.len();
        let m = &r.multipliers;
        let mut grad_l = vec![0.0; n];
        let mut grad_f = 0.0_f64;
        for (i, g) in grad_l.iter_mut().enumerate() {
            let (f, eq, ineq) = self.duals(&r.x, Some(i));
            grad_f = grad_f.max(f.d.abs());
            *g = f.d
                + eq.iter().zip(&m.eq).map(|(c, l)| c.d * l).sum::<f64>()
                + ineq.iter().zip(&m.ineq).map(|(c, l)| c.d * l).sum::<f64>()
                + m.bounds[i];
        }
        let stationarity = grad_l.iter().fold(0.0_f64, |a, g| a.max(g.abs())) / grad_f.max(1.0);
        let (_, _, ineq) = self.duals(&r.x, None);
        let mut comp = 0.0_f64;
        let mut sign = 0.0_f64;
        for (c, l) in ineq.iter().zip(&m.ineq) {
            comp = comp.max((c.v * l).abs());
            sign = sign.max(-l);
        }
        for i in 0..n {
            let b = m.bounds[i];
            let gap = if b > 0.0 {
                self.upper[i] - r.x[i]
            } else {
                r.x[i] - self.lower[i]
            };
            if b != 0.0 {
                comp = comp.max(if gap.is_finite() {
                    (b * gap).abs()
                } else {
                    f64::INFINITY
                });
            }
        }
        (stationarity, comp, sign)
    }
}

impl Nlp for HsProblem {
    fn num_vars(&self) -> usize {
        self.x0.len()
    }
    fn num_eq(&self) -> usize {
        self.eq.len()
    }
    fn num_ineq(&self) -> usize {
        self.ineq.len()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lower.clone(), self.upper.clone())
    }
    fn evaluate(&self, x: &[f64]) -> Result<Evaluation, EvalError> {
        let (f, eq, ineq) = self.duals(x, None);
        Ok(Evaluation {
            objective: f.v,
            eq: eq.iter().map(|c| c.v).collect(),
            ineq: ineq.iter().map(|c| c.v).collect(),
        })
    }
}
