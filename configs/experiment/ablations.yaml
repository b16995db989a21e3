# @package _global_
# Every ablation of the paper's terms (which its Limitations section leaves open), all scenes.
#   joinjax eval -m experiment=ablations
sweep: ablations
n_seeds: 10
hydra:
  sweeper:
    params:
      method: join,no_sd,no_soee,no_sobase,isotropic,no_runway,random_grasp,anygrasp_standin
      scene: box_lift,open_bottle,stir_pot,pour,tray_lift,open_jar
      seed: 0
