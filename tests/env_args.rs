//! Environment ids as data: canonical ids, argument errors, the user's own
//! model files, model hashes and file names.

mod common;

use mgail::env::{self, EnvError};
use mgail::rng;

#[test]
fn todays_ids_are_their_own_canonical_ids() {
    for id in env::env_ids() {
        assert_eq!(env::canonical_id(id).unwrap(), id);
        assert_eq!(env::make(id).unwrap().spec().id, id);
    }
}

#[test]
fn canonical_ids_sort_keys_drop_defaults_and_write_repr() {
    let cases = [
        ("Hopper-v5:ctrl_cost_weight=0.001", "Hopper-v5"),
        ("Hopper-v5:ctrl_cost_weight=1e-3,frame_skip=4,xml_file=hopper.xml", "Hopper-v5"),
        ("Hopper-v5:healthy_z_range=( 0.7, inf )", "Hopper-v5"),
        ("Walker2d-v5:forward_reward_weight=-1", "Walker2d-v5:forward_reward_weight=-1.0"),
        (
            "Walker2d-v5:healthy_z_range=(0.5, 3),forward_reward_weight=-.2",
            "Walker2d-v5:forward_reward_weight=-0.2,healthy_z_range=(0.5,3.0)",
        ),
        ("Ant-v5:forward_reward_weight=1,include_cfrc_ext_in_observation=False", "Ant-v5:include_cfrc_ext_in_observation=False"),
        ("Ant-v5:main_body=1", "Ant-v5"),
        ("Ant-v5:main_body='torso'", "Ant-v5:main_body=torso"),
        ("Humanoid-v5:contact_cost_weight=0.00001", "Humanoid-v5:contact_cost_weight=1e-05"),
        ("Hopper-v5:xml_file='./my model.xml'", "Hopper-v5:xml_file='./my model.xml'"),
        ("Hopper-v5:xml_file=./models/h.xml", "Hopper-v5:xml_file=./models/h.xml"),
        ("Pendulum-v1:g=9.81", "Pendulum-v1:g=9.81"),
        ("Reacher-v5:reward_dist_weight=1", "Reacher-v5"),
    ];
    for (id, canonical) in cases {
        assert_eq!(env::canonical_id(id).unwrap(), canonical, "{id}");
        // Canonical ids are fixed points.
        assert_eq!(env::canonical_id(canonical).unwrap(), canonical);
    }
}

#[test]
fn argument_errors_name_the_key_and_the_problem() {
    let cases = [
        ("Hopper-v5:ctrl_cost=0.1", "`ctrl_cost`", "ctrl_cost_weight, healthy_reward"),
        ("Hopper-v5:ctrl_cost_weight=abc", "ctrl_cost_weight", "expected float, got string abc"),
        ("Hopper-v5:terminate_when_unhealthy=1", "terminate_when_unhealthy", "expected bool"),
        ("Hopper-v5:healthy_z_range=0.5", "healthy_z_range", "expected tuple[float, float]"),
        ("Hopper-v5:healthy_z_range=(2.0,1.0)", "healthy_z_range", "low end above high end"),
        ("Hopper-v5:frame_skip=0", "frame_skip", "at least 1"),
        ("Hopper-v5:ctrl_cost_weight=nan", "ctrl_cost_weight", "finite"),
        ("Hopper-v5:default_camera_config=1", "default_camera_config", "rendering"),
        ("Hopper-v5:ctrl_cost_weight=(1", "Hopper-v5:ctrl_cost_weight=(1", "unbalanced"),
        ("Hopper-v9", "Hopper-v9", "Humanoid-v5"),
        ("Hopper-v5:xml_file=hoper.xml", "hoper.xml", "asset files"),
        ("Ant-v5:main_body=head", "a body named `head`", "ant.xml"),
        ("Ant-v5:main_body=99", "a body 99", "ant.xml"),
    ];
    for (id, a, b) in cases {
        let Err(err) = env::make(id) else { panic!("{id} was accepted") };
        let text = err.to_string();
        assert!(text.contains(a) && text.contains(b), "{id}: `{text}` lacks `{a}` or `{b}`");
    }
}

fn temp_dir(tag: &str) -> common::TempDir {
    common::TempDir::new(&format!("env-args-{tag}"))
}

fn asset(name: &str) -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".deps/gymnasium-1.4.0/assets").join(name)).unwrap()
}

#[test]
fn a_copy_of_the_asset_gives_the_same_numbers_and_hash() {
    let dir = temp_dir("copy");
    let path = dir.join("hopper.xml");
    std::fs::write(&path, asset("hopper.xml")).unwrap();
    let id = format!("Hopper-v5:xml_file={}", path.display());
    let (mut mine, mut gym) = (env::make(&id).unwrap(), env::make("Hopper-v5").unwrap());
    assert_eq!(mine.spec().id, id);
    assert_eq!(mine.reset(&mut rng::from_seed(3)), gym.reset(&mut rng::from_seed(3)));
    for t in 0..50 {
        let a: Vec<f64> = (0..3).map(|j| ((t * 3 + j) as f64).sin()).collect();
        assert_eq!(mine.step(&a).unwrap(), gym.step(&a).unwrap());
    }
    assert_eq!(env::model_hash(&id).unwrap(), env::model_hash("Hopper-v5").unwrap());
    assert_eq!(env::model_hash("Pendulum-v1").unwrap(), None);
}

#[test]
fn sizes_follow_the_users_model() {
    let dir = temp_dir("sizes");
    // Swimmer with a fourth link: one more joint, one more actuator.
    let xml = asset("swimmer.xml")
        .replace(
            r#"<body name="back" pos="-1 0 0">"#,
            r#"<body name="tail" pos="-1 0 0"><geom density="1000" fromto="0 0 0 -1 0 0" size="0.1" type="capsule"/><joint axis="0 0 1" limited="true" name="motor3_rot" pos="0 0 0" range="-100 100" type="hinge"/></body><body name="back" pos="-1 0 0">"#,
        )
        .replace("</actuator>", r#"<motor ctrllimited="true" ctrlrange="-1 1" gear="150.0" joint="motor3_rot"/></actuator>"#);
    let path = dir.join("swimmer4.xml");
    std::fs::write(&path, &xml).unwrap();
    let id = format!("Swimmer-v5:xml_file={}", path.display());
    let plain = env::make("Swimmer-v5").unwrap();
    let mut four = env::make(&id).unwrap();
    let (s, p) = (four.spec().clone(), plain.spec().clone());
    assert_eq!((s.nq, s.nv, s.action_dim(), s.obs_dim), (p.nq + 1, p.nv + 1, p.action_dim() + 1, p.obs_dim + 2));
    assert_eq!(four.reset(&mut rng::from_seed(1)).len(), s.obs_dim);
    assert_ne!(env::model_hash(&id).unwrap(), env::model_hash("Swimmer-v5").unwrap());

    // A Reacher model without the body its reward reads.
    let path = dir.join("reacher.xml");
    std::fs::write(&path, asset("reacher.xml").replace(r#"name="fingertip""#, r#"name="tip""#)).unwrap();
    let err = env::make(&format!("Reacher-v5:xml_file={}", path.display())).err().expect("accepted a model without a fingertip");
    assert!(matches!(&err, EnvError::ModelLacks { what, .. } if what.contains("fingertip")), "{err}");
    assert!(err.to_string().contains("reacher.xml"), "{err}");
}

#[test]
fn file_names_keep_todays_folders() {
    for id in ["Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Ant-v5"] {
        assert_eq!(env::file_name(id), id.to_lowercase());
    }
    let names: std::collections::BTreeSet<String> = env::env_ids().iter().map(|id| env::file_name(id)).collect();
    assert_eq!(names.len(), env::env_ids().len());
    for name in &names {
        assert!(!name.contains([':', '/', '=', ',', '(', ')', ' ', '\'']), "{name}");
    }
}

#[test]
fn contact_forces_are_the_last_part_of_the_observation() {
    assert_eq!(env::observation_prefix("Ant-v5", env::ANT_NO_CONTACT_OBS), Some(27));
    assert_eq!(env::observation_prefix("Humanoid-v5", "Humanoid-v5:include_cfrc_ext_in_observation=False"), Some(348 - 78));
    assert_eq!(env::observation_prefix(env::ANT_NO_CONTACT_OBS, "Ant-v5"), None);
    assert_eq!(env::observation_prefix("Hopper-v5", "Walker2d-v5"), None);
    let (mut full, mut short) =
        (env::make("Humanoid-v5").unwrap(), env::make("Humanoid-v5:include_cfrc_ext_in_observation=False").unwrap());
    let (a, b) = (full.reset(&mut rng::from_seed(2)), short.reset(&mut rng::from_seed(2)));
    assert_eq!(a[..270], b[..]);
    let step = vec![0.1; 17];
    let (s1, s2) = (full.step(&step).unwrap(), short.step(&step).unwrap());
    assert_eq!((s1.reward, &s1.obs[..270]), (s2.reward, &s2.obs[..]));
}

#[test]
fn every_task_lists_its_arguments_with_defaults() {
    for task in env::TASKS {
        let args = task.arguments();
        assert!(!args.is_empty() || task.id == "Pendulum-v1", "{}", task.id);
        for a in &args {
            assert!(!a.doc.is_empty(), "{}: {} has no doc", task.id, a.name);
            // Every listed default reads back as the default.
            let id = format!("{}:{}={}", task.id, a.name, a.default);
            assert_eq!(env::canonical_id(&id).unwrap(), task.id, "{id}");
        }
    }
    let hopper = env::task("Hopper-v5").unwrap().arguments();
    let z = hopper.iter().find(|a| a.name == "healthy_z_range").unwrap();
    assert_eq!((z.ty, z.default.as_str()), ("tuple[float, float]", "(0.7,inf)"));
}

#[test]
fn the_users_model_file_is_part_of_every_identity_that_records_its_id() {
    use mgail::data::dataset::{Arrays, Dataset, DatasetMeta};
    use mgail::rl::expert::{self, ExpertConfig};
    let dir = temp_dir("identity");
    let path = dir.join("swimmer.xml");
    std::fs::write(&path, asset("swimmer.xml")).unwrap();
    let id = format!("Swimmer-v5:xml_file={}", path.display());
    let sha = mgail::io::sha256_hex(asset("swimmer.xml").as_bytes());
    assert_eq!(env::xml_file_sha256(&id).unwrap().as_deref(), Some(sha.as_str()));
    assert_eq!(env::identity_files(&id).unwrap()["xml_file"]["sha256"], sha.as_str());
    // Ids without `xml_file` keep the identities they had.
    for plain in ["Swimmer-v5", "Walker2d-v5:forward_reward_weight=-1.0", "Pendulum-v1"] {
        assert_eq!(env::xml_file_sha256(plain).unwrap(), None, "{plain}");
        assert!(env::identity_files(plain).unwrap().is_empty(), "{plain}");
        assert_eq!(DatasetMeta::new(plain, "test", 0, serde_json::json!({})).model_sha256, None, "{plain}");
    }

    // A run's identity: run.json holds the hash.
    let out = dir.join("expert");
    let config = ExpertConfig {
        iterations: 1,
        samples_per_iteration: 200,
        workers: 1,
        update_threads: 1,
        eval_episodes: 1,
        ..ExpertConfig::paper(&id)
    };
    expert::run(&config, &out, &mut |_| {}).unwrap();
    assert!(std::fs::read_to_string(out.join("run.json")).unwrap().contains(&sha));

    // A dataset's metadata records it; data made with another file's
    // content are refused by name.
    let meta = DatasetMeta::new(&id, "test", 0, serde_json::json!({}));
    assert_eq!(meta.model_sha256.as_deref(), Some(sha.as_str()));
    let arrays = || Arrays {
        obs_dim: 8,
        act_dim: 2,
        observations: vec![0.0; 8],
        actions: vec![0.0; 2],
        rewards: vec![0.0],
        next_observations: vec![0.0; 8],
        terminated: vec![false],
        truncated: vec![true],
        episode_id: vec![0],
    };
    Dataset::new(meta.clone(), arrays()).unwrap();

    // The same id, another model content.
    std::fs::write(&path, asset("swimmer.xml") + "<!-- edited -->\n").unwrap();
    assert_ne!(env::xml_file_sha256(&id).unwrap().as_deref(), Some(sha.as_str()));
    let err = Dataset::new(meta, arrays()).expect_err("accepted data of another model file").to_string();
    assert!(err.contains("metadata.model_sha256") && err.contains(&sha), "{err}");
    let err = expert::run(&ExpertConfig { iterations: 2, ..config }, &out, &mut |_| {}).expect_err("resumed with another model file");
    assert!(err.to_string().contains("run.json") && err.to_string().contains("other data"), "{err}");

    // Its folder name is one plain path component.
    for name in [env::folder_name(&id), env::file_name(&id)] {
        assert!(!name.contains('/') && !name.contains(':') && !name.contains('='), "{name}");
    }
    assert_eq!(env::folder_name("Hopper-v5"), "Hopper-v5");
}
