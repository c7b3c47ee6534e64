hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/${density.model}_seed${seed}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra._internal.core_plugins.basic_launcher.BasicLauncher
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: RUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.mode=RUN
    task:
    - env.name=Hopper-v5
    - density.model=made
    - sac.total_frames=1000000
    - seed=0
    - logger.log_dir=/root/runs/ndi_hopper
    - logger.exp_name=skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy
    - threads=1
    - env.max_episode_steps=1000
    - eval.interval=10000
    - checkpoint.interval=10000
    - progress=false
    - reward.critic=fixed
    - reward.absorbing_reward=off_support
    - reward.absorbing_relative=true
    - reward.shape=log_soft_floor
    - reward.ceiling_quantile=0.99
    - reward.occupancy_entropy=1.0
    - demonstrations.skip_first_steps=50
  job:
    name: ndi_sac
    chdir: false
    override_dirname: checkpoint.interval=10000,demonstrations.skip_first_steps=50,density.model=made,env.max_episode_steps=1000,env.name=Hopper-v5,eval.interval=10000,logger.exp_name=skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy,logger.log_dir=/root/runs/ndi_hopper,progress=false,reward.absorbing_relative=true,reward.absorbing_reward=off_support,reward.ceiling_quantile=0.99,reward.critic=fixed,reward.occupancy_entropy=1.0,reward.shape=log_soft_floor,sac.total_frames=1000000,seed=0,threads=1
    id: ???
    num: ???
    config_name: ndi_sac
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /root/snap45
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /root/snap45/examples/config
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: /root/runs/ndi_hopper/skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy/Hopper-v5/made_seed0
    choices:
      runtime: default
      checkpoint: resumable
      logger: csv
      eval: periodic
      sac: continuous
      demonstrations: expert
      env: point_reach
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: basic
      hydra/output: default
  verbose: false
