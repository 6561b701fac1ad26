//! The load-time check of API calls whose arguments are known then
//! (literals or the show's parameters): a call that would fail whenever it
//! runs is an error at load. Called by
//! [`super::ScriptHost::check_constant_calls`].

use rhai::Dynamic;

use super::Known;
use super::api::{gaze_target, rate_problem, twist_problem};

/// An argument known at load time, and the parameter it came from.
pub(super) struct Constant {
    value: Dynamic,
    param: Option<String>,
}

impl Constant {
    pub(super) fn number(&self) -> Option<f64> {
        self.value
            .as_float()
            .ok()
            .or_else(|| self.value.as_int().ok().map(|i| i as f64))
    }
    fn text(&self) -> Option<String> {
        self.value
            .clone()
            .into_immutable_string()
            .ok()
            .map(|s| s.to_string())
    }
    /// " (`name` is V in the show's params)" for a parameter.
    fn param_note(&self) -> String {
        match (&self.param, self.number()) {
            (Some(p), Some(v)) => format!(" (`{p}` is {v} in the show's params)"),
            _ => String::new(),
        }
    }
}

/// `arg`'s value if it is known at load time.
pub(super) fn constant(arg: &rhai::Expr, params: &[(String, f64)]) -> Option<Constant> {
    if let rhai::Expr::Variable(v, _, _) = arg {
        let name = v.1.as_str();
        return params
            .iter()
            .find(|(n, _)| n == name)
            .map(|(n, x)| Constant {
                value: Dynamic::from_float(*x),
                param: Some(n.clone()),
            });
    }
    arg.get_literal_value(None)
        .map(|value| Constant { value, param: None })
}

/// The load-time check of one API call with the arguments known then.
pub(super) fn check_call(
    name: &str,
    args: &[Option<Constant>],
    known: &Known,
    params: &[(String, f64)],
) -> Result<(), String> {
    let text = |i: usize| {
        args.get(i)
            .and_then(|a| a.as_ref())
            .and_then(Constant::text)
    };
    let number = |i: usize| {
        args.get(i)
            .and_then(|a| a.as_ref())
            .and_then(|c| c.number().map(|v| (v, c.param_note())))
    };
    match name {
        "play" | "stop" => text(0).map_or(Ok(()), |n| known.clip(&n, name)),
        "play_at_rate" => {
            if let Some(n) = text(0) {
                known.clip(&n, name)?;
            }
            match (text(0), number(1)) {
                (Some(n), Some((r, why))) => rate_problem(&n, r).map_err(|e| e + why.as_str()),
                _ => Ok(()),
            }
        }
        "color" => text(0).map_or(Ok(()), |n| known.color(&n, name)),
        "colors" => match args.first().and_then(|a| a.as_ref()) {
            Some(c) => match c.value.clone().into_array() {
                Ok(items) if items.is_empty() => Err(
                    "colors([]): give at least one ball colour (an empty list would leave the figure blind)".into(),
                ),
                Ok(items) => items
                    .into_iter()
                    .filter_map(|i| i.into_immutable_string().ok())
                    .try_for_each(|n| known.color(&n, name)),
                Err(_) => Ok(()),
            },
            None => Ok(()),
        },
        "set_joint" | "release_joint" => text(0).map_or(Ok(()), |n| known.joint(&n, name)),
        "allow_twist" => number(0).map_or(Ok(()), |(v, why)| twist_problem(v).map_err(|e| e + why.as_str())),
        "gaze" => text(0).map_or(Ok(()), |t| gaze_target(&t).map(|_| ())),
        "pose" | "release_pose" => text(0).map_or(Ok(()), |n| known.pose(&n, name)),
        "get_var" | "set_var" => match text(0) {
            Some(v) if !known.vars.iter().any(|d| d.name == v) => Err(known.unknown_var(&v, name)),
            _ => Ok(()),
        },
        "param" => match text(0) {
            Some(p) if !params.iter().any(|(n, _)| *n == p) => {
                Err(format!(
                    "param(\"{p}\"): the show has no parameter `{p}`{}",
                    crate::diag::did_you_mean(&p, params.iter().map(|(n, _)| n))
                ))
            }
            _ => Ok(()),
        },
        _ => Ok(()),
    }
}
