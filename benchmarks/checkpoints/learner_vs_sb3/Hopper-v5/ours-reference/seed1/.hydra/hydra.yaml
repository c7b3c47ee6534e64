hydra:
  run:
    dir: /root/learner/Hopper-v5/ours-reference/seed1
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
    - hydra.run.dir=/root/learner/Hopper-v5/ours-reference/seed1
    - hydra.mode=RUN
    task:
    - env.name=Hopper-v5
    - seed=1
    - threads=1
    - progress=false
    - sac.total_frames=300000
    - sac.init_random_frames=1000
    - sac.frames_per_batch=50
    - sac.batch_size=256
    - sac.utd_ratio=1.0
    - eval.interval=10000
    - eval.episodes=5
    - checkpoint.interval=25000
    - sac.implementation=torchrl
    - sac.optimizer_layout=separate
    - sac.lean_policy=false
  job:
    name: train_expert
    chdir: false
    override_dirname: checkpoint.interval=25000,env.name=Hopper-v5,eval.episodes=5,eval.interval=10000,progress=false,sac.batch_size=256,sac.frames_per_batch=50,sac.implementation=torchrl,sac.init_random_frames=1000,sac.lean_policy=false,sac.optimizer_layout=separate,sac.total_frames=300000,sac.utd_ratio=1.0,seed=1,threads=1
    id: ???
    num: ???
    config_name: train_expert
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
    output_dir: /root/learner/Hopper-v5/ours-reference/seed1
    choices:
      runtime: default
      checkpoint: resumable
      logger: csv
      eval: periodic
      sac: continuous
      env: hopper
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
