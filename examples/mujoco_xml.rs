//! A MuJoCo task from your own XML model: InvertedPendulum-v5's cart-pole on a rail twice as long
//! (±2 m), written here, run by the InvertedPendulum task code (observation, reward,
//! termination) and trained with ZOAC and a linear policy.
//!
//! `cargo run --release --example mujoco_xml -- [steps] [seed]`
use zoac::core::{Algorithm, Env, EnvFactory, RunLimits, TrainConfig, Trainer, ZoacConfig};
use zoac::envs::mujoco::{InvertedPendulum, InvertedPendulumConfig};
use zoac::policies::{Linear, LinearConfig};

// ANCHOR: xml
const MODEL: &str = r#"<mujoco model="cart-pole, long rail">
  <compiler inertiafromgeom="true"/>
  <default>
    <joint armature="0" damping="1" limited="true"/>
    <geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
  </default>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.02"/>
  <worldbody>
    <geom name="rail" quat="0.707 0 0.707 0" size="0.02 2" type="capsule"/>
    <body name="cart">
      <joint axis="1 0 0" name="slider" range="-2 2" type="slide"/>
      <geom name="cart" quat="0.707 0 0.707 0" size="0.1 0.1" type="capsule"/>
      <body name="pole">
        <joint axis="0 1 0" name="hinge" range="-90 90" type="hinge"/>
        <geom fromto="0 0 0 0.001 0 0.6" name="cpole" size="0.049 0.3" type="capsule"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor ctrllimited="true" ctrlrange="-3 3" gear="100" joint="slider" name="slide"/>
  </actuator>
</mujoco>"#;
// ANCHOR_END: xml

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().map_or(Ok(100_000), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    // ANCHOR: factory
    // A path that starts with '/' or '.' is used as it is; a bare name is looked up in the
    // assets folder (third_party/mujoco/assets). The model is compiled once, here.
    let path = std::env::temp_dir().join(format!("zoac-long-rail-{}.xml", std::process::id()));
    std::fs::write(&path, MODEL)?;
    let xml_file = path.to_str().ok_or("temporary path is not UTF-8")?.to_string();
    let factory = InvertedPendulum::factory(InvertedPendulumConfig { xml_file, ..InvertedPendulumConfig::default() });
    std::fs::remove_file(&path)?;
    let factory = factory?;
    // ANCHOR_END: factory
    let probe = factory.make()?;
    let policy = Linear::new(probe.obs_dim(), probe.act_dim(), &LinearConfig::default())?;
    // A linear policy on this task wants larger σ and actor steps than the Hopper defaults.
    let zoac = ZoacConfig { sigma: 0.3, actor: zoac::core::AdamConfig::with_lr(0.1), ..ZoacConfig::default() };
    let config = TrainConfig { seed, algorithm: Algorithm::Zoac(zoac), eval_every: 5, ..TrainConfig::default() };
    let mut trainer = Trainer::new(config, factory, policy)?;
    let limits = RunLimits { max_env_steps: Some(steps), target_return: Some(1000.0), ..RunLimits::default() };
    let why = trainer.run(&limits, &mut [])?;
    let ret = trainer.evaluate()?.iter().sum::<f64>() / 10.0;
    println!("long rail: stopped ({why:?}) after {} steps; evaluation return {ret:.1} of 1000", trainer.env_steps());
    Ok(())
}
