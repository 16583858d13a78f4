//! Looking up algorithms and envs by name, with "did you mean" suggestions.

use super::RunError;
use drl_rl::registry::edit_distance;

/// The longest name worth comparing, and the most of a name an error echoes.
const MAX_NAME: usize = 100;

/// `name` as an error quotes it: cut at [`MAX_NAME`] characters.
pub fn echoed(name: &str) -> String {
    match name.char_indices().nth(MAX_NAME) {
        Some((end, _)) => format!("{}… ({} bytes)", &name[..end], name.len()),
        None => name.to_string(),
    }
}

/// The names among `known` closest to `name` (case-insensitive edit
/// distance, prefixes first), at most three.
pub fn nearest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    // No name is near one this long, and the distances would take seconds.
    if name.len() > MAX_NAME {
        return Vec::new();
    }
    let lower = name.to_lowercase();
    let mut scored: Vec<(usize, &str)> = known
        .into_iter()
        .map(|k| {
            let kl = k.to_lowercase();
            // An env id's name without its version (`cartpole` of `CartPole-v1`).
            let base = match kl.rsplit_once('-') {
                Some((b, v)) if v.starts_with('v') || v.contains('x') => b.to_string(),
                _ => kl.clone(),
            };
            let d = if !lower.is_empty() && (kl.starts_with(&lower) || lower.starts_with(&base)) {
                0
            } else {
                edit_distance(&lower, &kl).min(edit_distance(&lower, &base))
            };
            (d, k)
        })
        .collect();
    scored.sort();
    let limit = (lower.chars().count() / 2).clamp(2, 4);
    scored
        .into_iter()
        .filter(|(d, _)| *d <= limit)
        .take(3)
        .map(|(_, k)| k)
        .collect()
}

/// The registered env `id` (built in, or added with
/// `drl_envs::register`, as the Python package does for a user's env), or
/// a usage error suggesting the nearest ids.
pub fn env(id: &str) -> Result<drl_envs::EnvInfo, RunError> {
    if let Ok(info) = drl_envs::env_info(id) {
        return Ok(info);
    }
    let known: Vec<&'static str> = drl_envs::registered().iter().map(|i| i.id).collect();
    let suggestions = nearest(id, known.iter().copied());
    let hint = if suggestions.is_empty() {
        format!("known envs: {}", known.join(", "))
    } else {
        format!("did you mean {}?", suggestions.join(", "))
    };
    Err(RunError::usage(format!(
        "unknown env `{}`; {hint} (see `drl envs`)",
        echoed(id)
    )))
}

/// The registered algorithm `name`, or a usage error suggesting the nearest names.
pub fn algo(name: &str) -> Result<&'static drl_rl::AlgoSpec, RunError> {
    drl_rl::algo(name).map_err(|e| match e {
        drl_rl::RlError::UnknownAlgo { .. } => {
            let algos = drl_rl::algos();
            let suggestions = nearest(name, algos.iter().map(|a| a.name));
            let hint = if suggestions.is_empty() {
                format!(
                    "known algorithms: {}",
                    algos.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")
                )
            } else {
                format!("did you mean {}?", suggestions.join(", "))
            };
            RunError::usage(format!(
                "unknown algorithm `{}`; {hint} (see `drl algos`)",
                echoed(name)
            ))
        }
        other => other.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        let envs = [
            "CartPole-v1",
            "Pendulum-v1",
            "MountainCar-v0",
            "MountainCarContinuous-v0",
            "Acrobot-v1",
        ];
        assert_eq!(nearest("CartPole-v0", envs)[0], "CartPole-v1");
        assert_eq!(nearest("cartpole", envs)[0], "CartPole-v1");
        assert_eq!(nearest("Pendulum", envs)[0], "Pendulum-v1");
        assert!(nearest("zzzzzzzzzz", envs).is_empty());
        assert_eq!(nearest("dqm", ["dqn", "q-learning", "sarsa"]), vec!["dqn"]);
        assert_eq!(
            nearest("qlearning", ["dqn", "q-learning", "sarsa"])[0],
            "q-learning"
        );
    }
}
