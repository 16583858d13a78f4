//! The layers, the run-length rule and the errors of the typed configs.

use super::*;

config_struct! {
    /// Settings of a toy.
    pub struct Toy {
        /// Step size (1).
        learning_rate: f64 = 0.1 => positive,
        /// Episodes to train.
        episodes: usize = 10,
        /// Steps the schedule spans.
        total_timesteps: Horizon = Horizon::Auto,
        /// Widths.
        net_arch: Vec<usize> = vec![64, 64],
    }
}

fn set(pairs: &[(&str, &str)]) -> toml::Table {
    let pairs: Vec<(String, String)> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    overrides_table(&pairs)
}

#[test]
fn layers_merge_in_order_and_the_struct_round_trips() {
    let file = set(&[("episodes", "20"), ("learning_rate", "0.5")]);
    let cli = set(&[("learning_rate", "1e-3"), ("net_arch", "32,16")]);
    let toy: Toy = merge(
        &Toy::default(),
        &[
            Layer {
                source: "the file",
                table: &file,
            },
            Layer {
                source: "--set",
                table: &cli,
            },
        ],
    )
    .unwrap();
    assert_eq!(toy.episodes, 20);
    assert_eq!(toy.learning_rate, 1e-3);
    assert_eq!(toy.net_arch, vec![32, 16]);
    assert_eq!(toy.total_timesteps, Horizon::Auto);
    let table = to_table(&toy).unwrap();
    assert_eq!(table["total_timesteps"].as_str(), Some("auto"));
    let back: Toy = merge(
        &Toy::default(),
        &[Layer {
            source: "x",
            table: &table,
        }],
    )
    .unwrap();
    assert_eq!(back, toy);
}

/// The toy with one layer of `--set` pairs merged onto its defaults.
fn toy_with(pairs: &[(&str, &str)]) -> Result<Toy> {
    let table = set(pairs);
    merge(
        &Toy::default(),
        &[Layer {
            source: "--set",
            table: &table,
        }],
    )
}

#[test]
fn the_horizon_follows_the_run_unless_pinned() {
    assert_eq!(Horizon::Auto.resolve(3000), 3000);
    assert_eq!(Horizon::Steps(50_000).resolve(3000), 50_000);
    let toy = toy_with(&[("total_timesteps", "50000")]).unwrap();
    assert_eq!(toy.total_timesteps, Horizon::Steps(50_000));
}

#[test]
fn unknown_keys_suggest_and_bad_values_name_their_key() {
    let e = toy_with(&[("learning_rat", "0.1")])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("learning_rat") && e.contains("learning_rate"),
        "{e}"
    );
    let e = toy_with(&[("episodes", "many")]).unwrap_err().to_string();
    assert!(e.contains("`episodes`"), "{e}");
    let e = toy_with(&[("learning_rate", "-1")])
        .unwrap_err()
        .to_string();
    assert!(e.contains("must be a finite number > 0"), "{e}");
}

#[test]
fn values_read_as_toml() {
    assert_eq!(value_from_text("1e-3"), toml::Value::Float(1e-3));
    assert_eq!(value_from_text("true"), toml::Value::Boolean(true));
    assert_eq!(value_from_text("adam"), toml::Value::String("adam".into()));
    assert_eq!(
        value_from_text("\"adam\""),
        toml::Value::String("adam".into())
    );
    assert_eq!(
        value_from_text("[64, 64]"),
        toml::Value::Array(vec![toml::Value::Integer(64), toml::Value::Integer(64)])
    );
}
