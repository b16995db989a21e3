# @package hydra.help
# `joinjax plan --help`: a short usage and the common overrides first, then the config groups
# and the whole composed config.
app_name: joinjax plan
header: |
  usage: joinjax plan [key=value ...]          (joinjax demo: the same, robots' summary first)
         joinjax plan -m key=a,b [...]          a Hydra multirun: one plan per combination

  Plans one simulated scene end to end (Phase 1 annotation, Phase 2 base pose, Phase 3 grasp),
  prints the plan and writes plan.json into the run folder (outputs/plan/<time>_<scene>_seed<k>).

  Common overrides:
    scene=stir_pot                             the task scene (options below)
    --config-dir DIR scene=NAME                a scene file of your own: DIR/scene/NAME.yaml
    seed=2                                     the scene's variation seed
    robots.anchor=jaco2 robots.complement=tiago
                                               the pair of robots (kinova_gen3 | jaco2, stretch3 | tiago)
    viz=rrd | viz=spawn                        also write plan.rrd | open the rerun viewer
    annotator=gemini | annotator=replay annotator_dir=DIR
                                               Phase 1 from Gemini Robotics-ER | recorded replies
    planner.base_pose.weights=[0.5,0.25,0.25]  (w_d, w_oee, w_obase)
    planner.base_pose.spacing=0.05             Phase 2 grid spacing (m)
    planner.base_pose.refine=true              optax refinement of the best base poses
    planner.grasp.n_directions=128             Phase 3 approach directions
    x64=true                                   plan in float64
    hydra.run.dir=DIR                          where plan.json, plan.rrd and plan.log go
footer: |
  Every value above can be overridden as key=value. Errors are one line on stderr (exit 2);
  HYDRA_FULL_ERROR=1 shows the full traceback. --hydra-help lists Hydra's own flags.
template: |
  ${hydra.help.header}
  == Config groups (group=option) ==
  $APP_CONFIG_GROUPS

  == Config ==
  $CONFIG

  ${hydra.help.footer}
