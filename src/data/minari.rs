//! Minari datasets (today's standard for offline RL data) in and out.
//!
//! A Minari dataset directory holds `data/metadata.json` (dataset id,
//! Minari version, environment spec, observation and action spaces as
//! JSON strings, totals) and `data/main_data.hdf5`, with one group
//! `episode_{i}` per episode: `observations` (T + 1 rows: the initial and
//! the final observation included), `actions`, `rewards`, `terminations`,
//! `truncations` (T rows each) and an `infos` group. This is the layout
//! Minari 0.5 writes and reads; only Box observation and action spaces map
//! to our datasets.

use std::path::{Path, PathBuf};

use hdf5_metno as hdf5;
use serde_json::{Value, json};

use super::{Arrays, DataError, Dataset, DatasetMeta};
use crate::env;
use crate::io::write_atomic;

/// The Minari version whose layout we write.
pub const MINARI_VERSION: &str = "0.5.4";

fn hdf5_err(path: &Path, field: &str) -> impl Fn(hdf5::Error) -> DataError {
    let (path, field) = (path.to_owned(), field.to_owned());
    move |e| DataError::InFile { path: path.clone(), field: field.clone(), message: e.to_string() }
}

fn bad(path: &Path, field: &str, message: impl Into<String>) -> DataError {
    DataError::InFile { path: path.to_owned(), field: field.into(), message: message.into() }
}

/// Whether a field holds floats (observations, actions, rewards) or
/// booleans (terminations, truncations).
#[derive(Clone, Copy)]
enum Kind {
    Float,
    Bool,
}

/// Opens dataset `name` of `g` and checks its element type is `kind`.
/// Without the check HDF5 converts what it can (integers into floats,
/// silently) and refuses the rest in its own words; with it a field of
/// another type is named with both types.
fn dataset_of(g: &hdf5::Group, name: &str, kind: Kind, path: &Path, field: &str) -> Result<hdf5::Dataset, DataError> {
    use hdf5::types::TypeDescriptor as T;
    let ds = g.dataset(name).map_err(hdf5_err(path, field))?;
    let found = ds.dtype().and_then(|t| t.to_descriptor()).map_err(hdf5_err(path, field))?;
    let (ok, expected) = match kind {
        Kind::Float => (matches!(found, T::Float(_)), "floats (float32 or float64)"),
        Kind::Bool => (matches!(found, T::Boolean), "booleans"),
    };
    if ok { Ok(ds) } else { Err(bad(path, field, format!("HDF5 type {found}, expected {expected}"))) }
}

/// Parses JSON as Python's `json` writes it (which allows `Infinity`,
/// `-Infinity` and `NaN` for non-finite bounds of a Box space).
fn python_json(text: &str) -> Result<Value, serde_json::Error> {
    // The bounds are not used, so a non-finite one may become null.
    let fixed = text.replace("-Infinity", "null").replace("Infinity", "null").replace("NaN", "null");
    serde_json::from_str(&fixed)
}

/// A Box space's shape (its single dimension) from Minari's JSON string.
fn box_width(meta: &Value, key: &str, path: &Path) -> Result<usize, DataError> {
    let text = meta.get(key).and_then(Value::as_str).ok_or_else(|| bad(path, key, "missing"))?;
    let space = python_json(text).map_err(|e| bad(path, key, e.to_string()))?;
    if space.get("type").and_then(Value::as_str) != Some("Box") {
        return Err(bad(path, key, format!("only Box spaces are supported, found {}", space.get("type").unwrap_or(&Value::Null))));
    }
    match space.get("shape").and_then(Value::as_array).map(Vec::as_slice) {
        Some([w]) => w.as_u64().map(|w| w as usize).ok_or_else(|| bad(path, key, "shape is not a number")),
        other => Err(bad(path, key, format!("only 1-d Box spaces are supported, shape {other:?}"))),
    }
}

/// Reads the Minari dataset in `dir` into our format.
pub fn import(dir: &Path) -> Result<Dataset, DataError> {
    let (meta, env_id, obs_dim, act_dim) = read_metadata(dir)?;
    let h5_path = dir.join("data/main_data.hdf5");
    let a = read_episodes(&h5_path, obs_dim, act_dim)?;
    // Our own metadata survives a round trip through Minari.
    let ours: Option<DatasetMeta> = meta.get("mgail_metadata").and_then(|m| serde_json::from_value(m.clone()).ok());
    // Data made elsewhere: we do not know its environment or MuJoCo version.
    let dataset_meta = ours.unwrap_or_else(|| {
        let sampling = json!({
            "kind": "minari",
            "directory": dir.display().to_string(),
            "dataset_id": meta.get("dataset_id"),
            "minari_version": meta.get("minari_version"),
            "algorithm_name": meta.get("algorithm_name"),
        });
        DatasetMeta {
            env_version: "unknown (imported from Minari)".into(),
            mujoco_version: "unknown".into(),
            // Minari does not record the model file's content.
            model_sha256: None,
            ..DatasetMeta::new(&env_id, "imported", 0, sampling)
        }
    });
    Dataset::new(dataset_meta, a).map_err(|e| e.in_file(&h5_path))
}

/// `data/metadata.json` of the dataset in `dir`: the whole of it, our
/// environment id for its `env_spec`, and the observation and action
/// widths.
fn read_metadata(dir: &Path) -> Result<(Value, String, usize, usize), DataError> {
    let meta_path = dir.join("data/metadata.json");
    let text = std::fs::read_to_string(&meta_path).map_err(|source| DataError::Io { path: meta_path.clone(), source })?;
    // Python's `json` writes bare Infinity/NaN only for non-finite numbers;
    // try the standard parse first so strings that contain those words are
    // never touched.
    let meta =
        serde_json::from_str::<Value>(&text).or_else(|_| python_json(&text)).map_err(|e| bad(&meta_path, "metadata", e.to_string()))?;
    let spec_text = meta.get("env_spec").and_then(Value::as_str).ok_or_else(|| bad(&meta_path, "env_spec", "missing"))?;
    let spec = python_json(spec_text).map_err(|e| bad(&meta_path, "env_spec", e.to_string()))?;
    let gym_id = spec.get("id").and_then(Value::as_str).ok_or_else(|| bad(&meta_path, "env_spec.id", "missing"))?;
    // A dataset recorded with keyword arguments is of another environment
    // than the id's default one.
    let kwargs = spec.get("kwargs").cloned().unwrap_or_else(|| json!({}));
    let env_id = match env::from_gymnasium_call(gym_id, &kwargs) {
        Some(id) => id.to_owned(),
        None if kwargs.as_object().is_none_or(|m| m.is_empty()) => gym_id.to_owned(),
        None => {
            return Err(bad(
                &meta_path,
                "env_spec.kwargs",
                format!("{gym_id} with keyword arguments {kwargs} is not an environment of ours"),
            ));
        }
    };
    let obs_dim = box_width(&meta, "observation_space", &meta_path)?;
    let act_dim = box_width(&meta, "action_space", &meta_path)?;
    Ok((meta, env_id, obs_dim, act_dim))
}

/// The episodes (`episode_<id>` groups, in id order) of Minari's
/// `main_data.hdf5` as our arrays, each checked against the widths.
fn read_episodes(h5_path: &Path, obs_dim: usize, act_dim: usize) -> Result<Arrays, DataError> {
    let file = hdf5::File::open(h5_path).map_err(hdf5_err(h5_path, "file"))?;
    let mut groups: Vec<(u64, String)> = file
        .member_names()
        .map_err(hdf5_err(h5_path, "file"))?
        .into_iter()
        .filter_map(|n| n.strip_prefix("episode_").and_then(|i| i.parse().ok()).map(|i| (i, n.clone())))
        .collect();
    groups.sort();
    if let Some(w) = groups.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(bad(h5_path, &w[1].1, format!("episode id {} also names {}", w[1].0, w[0].1)));
    }
    if groups.is_empty() {
        return Err(bad(h5_path, "episodes", "no episode_* group"));
    }
    let mut a = Arrays { obs_dim, act_dim, ..Arrays::default() };
    for (id, name) in &groups {
        let g = file.group(name).map_err(hdf5_err(h5_path, name))?;
        let field = |f: &str| format!("{name}/{f}");
        let read2 = |f: &str| -> Result<(Vec<usize>, Vec<f64>), DataError> {
            let ds = dataset_of(&g, f, Kind::Float, h5_path, &field(f))?;
            let v: Vec<f64> = ds.read_raw().map_err(hdf5_err(h5_path, &field(f)))?;
            Ok((ds.shape(), v))
        };
        let (obs_shape, obs) = read2("observations")?;
        let (act_shape, actions) = read2("actions")?;
        let read = |f: &str, kind| dataset_of(&g, f, kind, h5_path, &field(f));
        let rewards: Vec<f64> = read("rewards", Kind::Float)?.read_raw().map_err(hdf5_err(h5_path, &field("rewards")))?;
        let term: Vec<bool> = read("terminations", Kind::Bool)?.read_raw().map_err(hdf5_err(h5_path, &field("terminations")))?;
        let trunc: Vec<bool> = read("truncations", Kind::Bool)?.read_raw().map_err(hdf5_err(h5_path, &field("truncations")))?;
        let t = rewards.len();
        if obs_shape != [t + 1, obs_dim] {
            return Err(bad(h5_path, &field("observations"), format!("shape {obs_shape:?}, expected [{}, {obs_dim}]", t + 1)));
        }
        if act_shape != [t, act_dim] || term.len() != t || trunc.len() != t {
            return Err(bad(
                h5_path,
                name,
                format!("actions {act_shape:?}, {} terminations, {} truncations for {t} rewards", term.len(), trunc.len()),
            ));
        }
        a.observations.extend_from_slice(&obs[..t * obs_dim]);
        a.next_observations.extend_from_slice(&obs[obs_dim..]);
        a.actions.extend(actions);
        a.rewards.extend(rewards);
        a.terminated.extend(term);
        a.truncated.extend(trunc);
        a.episode_id.extend(std::iter::repeat_n(*id as i64, t));
    }
    Ok(a)
}

/// Gymnasium's registration of our environments, as Minari stores it.
fn env_spec_json(env_id: &str, max_episode_steps: usize) -> Value {
    let (env_id, kwargs) = env::gymnasium_call(env_id);
    let (entry, threshold) = match env_id {
        "Pendulum-v1" => ("gymnasium.envs.classic_control.pendulum:PendulumEnv", Value::Null),
        "HalfCheetah-v5" => ("gymnasium.envs.mujoco.half_cheetah_v5:HalfCheetahEnv", json!(4800.0)),
        "Hopper-v5" => ("gymnasium.envs.mujoco.hopper_v5:HopperEnv", json!(3800.0)),
        "Walker2d-v5" => ("gymnasium.envs.mujoco.walker2d_v5:Walker2dEnv", Value::Null),
        "Ant-v5" => ("gymnasium.envs.mujoco.ant_v5:AntEnv", json!(6000.0)),
        _ => ("", Value::Null),
    };
    json!({
        "id": env_id, "entry_point": entry, "reward_threshold": threshold, "nondeterministic": false,
        "max_episode_steps": max_episode_steps, "order_enforce": true, "disable_env_checker": false,
        "kwargs": kwargs, "additional_wrappers": [], "vector_entry_point": null,
    })
}

/// A Box space in Minari's JSON, infinite bounds written as Python does.
fn box_json(dtype: &str, low: &[f64], high: &[f64]) -> String {
    let list = |v: &[f64]| -> String {
        let items: Vec<String> = v
            .iter()
            .map(|x| if x.is_infinite() { if *x > 0.0 { "Infinity".into() } else { "-Infinity".into() } } else { format!("{x:?}") })
            .collect();
        format!("[{}]", items.join(", "))
    };
    format!(r#"{{"type": "Box", "dtype": "{dtype}", "shape": [{}], "low": {}, "high": {}}}"#, low.len(), list(low), list(high))
}

/// Writes `dataset` as the Minari dataset `dataset_id` in `dir` (which
/// must not exist yet; it is assembled beside it and renamed into place).
pub fn export(dataset: &Dataset, dir: &Path, dataset_id: &str) -> Result<(), DataError> {
    if dir.exists() {
        return Err(bad(dir, "directory", "exists already; choose a new one"));
    }
    let env = env::make(&dataset.meta.env_id).map_err(|e| bad(dir, "env_id", e.to_string()))?;
    let spec = env.spec();
    // Gymnasium's observation dtype: float64 for the MuJoCo tasks, float32
    // for Pendulum; actions are float32 Boxes in every task.
    let obs_f32 = spec.id == "Pendulum-v1";
    let staging: PathBuf = dir.with_extension(format!("partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    let result = write_staging(dataset, &staging, dataset_id, obs_f32, spec);
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&staging);
    }
    result?;
    std::fs::rename(&staging, dir).map_err(|source| DataError::Io { path: dir.to_owned(), source })
}

fn write_staging(dataset: &Dataset, staging: &Path, dataset_id: &str, obs_f32: bool, spec: &env::EnvSpec) -> Result<(), DataError> {
    let data_dir = staging.join("data");
    std::fs::create_dir_all(&data_dir).map_err(|source| DataError::Io { path: data_dir.clone(), source })?;
    let h5_path = data_dir.join("main_data.hdf5");
    {
        let file = hdf5::File::create(&h5_path).map_err(hdf5_err(&h5_path, "file"))?;
        let (d, k) = (dataset.obs_dim(), dataset.act_dim());
        for (j, (_, rows)) in dataset.episodes().iter().enumerate() {
            let name = format!("episode_{j}");
            let err = hdf5_err(&h5_path, &name);
            let g = file.create_group(&name).map_err(&err)?;
            let t = rows.len();
            let mut obs: Vec<f64> = dataset.observations[rows.start * d..rows.end * d].to_vec();
            obs.extend_from_slice(&dataset.next_observations[(rows.end - 1) * d..rows.end * d]);
            if obs_f32 {
                let o: Vec<f32> = obs.iter().map(|&x| x as f32).collect();
                g.new_dataset_builder().with_data(&ndarray_2d(&o, t + 1, d)).create("observations").map_err(&err)?;
            } else {
                g.new_dataset_builder().with_data(&ndarray_2d(&obs, t + 1, d)).create("observations").map_err(&err)?;
            }
            let acts: Vec<f32> = dataset.actions[rows.start * k..rows.end * k].iter().map(|&x| x as f32).collect();
            g.new_dataset_builder().with_data(&ndarray_2d(&acts, t, k)).create("actions").map_err(&err)?;
            g.new_dataset_builder().with_data(&dataset.rewards[rows.clone()]).create("rewards").map_err(&err)?;
            g.new_dataset_builder().with_data(&dataset.terminated[rows.clone()]).create("terminations").map_err(&err)?;
            g.new_dataset_builder().with_data(&dataset.truncated[rows.clone()]).create("truncations").map_err(&err)?;
            g.create_group("infos").map_err(&err)?;
            g.new_attr::<i64>().create("id").and_then(|a| a.write_scalar(&(j as i64))).map_err(&err)?;
            g.new_attr::<i64>().create("total_steps").and_then(|a| a.write_scalar(&(t as i64))).map_err(&err)?;
        }
    }
    let (obs_low, obs_high) = if obs_f32 {
        (vec![-1.0, -1.0, -8.0], vec![1.0, 1.0, 8.0])
    } else {
        (vec![f64::NEG_INFINITY; spec.obs_dim], vec![f64::INFINITY; spec.obs_dim])
    };
    let act_low: Vec<f64> = spec.action_low.iter().map(|&x| f64::from(x as f32)).collect();
    let act_high: Vec<f64> = spec.action_high.iter().map(|&x| f64::from(x as f32)).collect();
    let meta = json!({
        "total_episodes": dataset.episodes().len(),
        "total_steps": dataset.len(),
        "data_format": "hdf5",
        "observation_space": box_json(if obs_f32 { "float32" } else { "float64" }, &obs_low, &obs_high),
        "action_space": box_json("float32", &act_low, &act_high),
        "env_spec": env_spec_json(&spec.id, spec.max_episode_steps).to_string(),
        "dataset_id": dataset_id,
        "algorithm_name": format!("mgail {}", dataset.meta.role),
        "author": ["mgail"],
        "author_email": [""],
        "code_permalink": "",
        "minari_version": MINARI_VERSION,
        "mgail_metadata": dataset.meta,
    });
    let meta_path = data_dir.join("metadata.json");
    write_atomic(&meta_path, serde_json::to_string(&meta).expect("serialises").as_bytes())
        .map_err(|source| DataError::Io { path: meta_path, source })
}

fn ndarray_2d<T: Clone>(v: &[T], rows: usize, cols: usize) -> ndarray::Array2<T> {
    ndarray::Array2::from_shape_vec((rows, cols), v.to_vec()).expect("shape agrees")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::collect::{Budget, collect};
    use crate::data::dataset::tests::meta;
    use crate::rl::GaussianPolicy;
    use crate::rng;

    #[test]
    fn export_then_import_round_trips() {
        let dir = std::env::temp_dir().join(format!("mgail-minari-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let p = GaussianPolicy::new(11, &[8], 3, 0.0, &mut rng::from_seed(0));
        let d = Dataset::new(meta("Hopper-v5"), collect(&p, "Hopper-v5", Budget::Transitions(300), true, 3).unwrap()).unwrap();
        let target = dir.join("hopper-test-v0");
        export(&d, &target, "hopper/test-v0").unwrap();
        let back = import(&target).unwrap();
        assert_eq!(back.observations, d.observations, "float64 observations are exact");
        assert_eq!(back.meta, d.meta, "our metadata rides along");
        assert_eq!(back.rewards, d.rewards);
        assert_eq!(back.terminated, d.terminated);
        assert_eq!(back.episode_id, d.episode_id);
        // Actions pass through float32 (Gymnasium's action dtype); the
        // policy's actions are f32 already, so nothing is lost.
        assert_eq!(back.actions, d.actions);
        assert!(export(&d, &target, "again").is_err(), "never overwrites");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// An environment made with keyword arguments is written as Gymnasium's
    /// id with those arguments, and read back as ours from them alone.
    #[test]
    fn keyword_arguments_name_the_environment() {
        let dir = std::env::temp_dir().join(format!("mgail-minari-kwargs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let id = env::ANT_NO_CONTACT_OBS;
        let p = GaussianPolicy::new(27, &[8], 8, 0.0, &mut rng::from_seed(0));
        let d = Dataset::new(meta(id), collect(&p, id, Budget::Transitions(50), true, 3).unwrap()).unwrap();
        let target = dir.join("ant-test-v0");
        export(&d, &target, "ant/test-v0").unwrap();
        let path = target.join("data/metadata.json");
        let mut m: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let spec: Value = serde_json::from_str(m["env_spec"].as_str().unwrap()).unwrap();
        assert_eq!(spec["id"], "Ant-v5");
        assert_eq!(spec["kwargs"], json!({ "include_cfrc_ext_in_observation": false }));
        // As if made elsewhere: without our metadata, the spec alone names it.
        m.as_object_mut().unwrap().remove("mgail_metadata");
        std::fs::write(&path, m.to_string()).unwrap();
        assert_eq!(import(&target).unwrap().meta.env_id, id);
        // Arguments we do not have are an error naming the field.
        let other = m["env_spec"].as_str().unwrap().replace("include_cfrc_ext_in_observation", "frame_skip");
        m["env_spec"] = Value::String(other);
        std::fs::write(&path, m.to_string()).unwrap();
        let e = import(&target).unwrap_err().to_string();
        assert!(e.contains("metadata.json") && e.contains("env_spec.kwargs") && e.contains("frame_skip"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// A field of another type (strings for rewards, floats for flags,
    /// integers for observations) is an error naming the file, the field,
    /// the type found and the type expected.
    #[test]
    fn a_field_of_another_type_is_named_with_both_types() {
        let dir = std::env::temp_dir().join(format!("mgail-minari-types-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let p = GaussianPolicy::new(3, &[8], 1, 0.0, &mut rng::from_seed(0));
        let d = Dataset::new(meta("Pendulum-v1"), collect(&p, "Pendulum-v1", Budget::Transitions(400), true, 3).unwrap()).unwrap();
        for (field, write) in [("rewards", 0), ("terminations", 1), ("observations", 2)] {
            let target = dir.join(format!("pendulum-{field}-v0"));
            export(&d, &target, "pendulum/test-v0").unwrap();
            let h5 = target.join("data/main_data.hdf5");
            {
                let file = hdf5::File::open_rw(&h5).unwrap();
                let g = file.group("episode_0").unwrap();
                g.unlink(field).unwrap();
                match write {
                    0 => {
                        let text: Vec<hdf5::types::VarLenUnicode> = (0..200).map(|_| "x".parse().unwrap()).collect();
                        g.new_dataset_builder().with_data(&text).create(field).unwrap();
                    }
                    1 => {
                        g.new_dataset_builder().with_data(&vec![0.5f64; 200]).create(field).unwrap();
                    }
                    _ => {
                        g.new_dataset_builder().with_data(&ndarray::Array2::<i32>::zeros((201, 3))).create(field).unwrap();
                    }
                }
            }
            let e = import(&target).unwrap_err().to_string();
            let expected = [
                "HDF5 type unicode (var len), expected floats (float32 or float64)",
                "HDF5 type float64, expected booleans",
                "HDF5 type int32, expected floats (float32 or float64)",
            ][write];
            assert!(e.contains("main_data.hdf5") && e.contains(&format!("episode_0/{field}: {expected}")), "{e}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }
}
