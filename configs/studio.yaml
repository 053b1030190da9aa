# python -m pickplace.studio: a local web app to review and correct a dataset's boxes.
defaults:
  - data: synthetic            # the dataset served: data=partscounter, data=yolo data.root=PATH, ...
  - extractor: robust          # proposes unlabelled boxes when no weights= is given
  - _self_
  - override hydra/job_logging: stdout   # terminal only

host: 127.0.0.1               # where it listens; any other address needs studio.token=
port: 8765                    # the port; 0: any free one (the printed line says which)
weights: null                 # an export for proposals (not read yet: said, and the extractor proposes)
page: frames                  # the page the printed address opens on
studio:
  audit: experiments/studio/${data.name}.audit.json  # where corrections go (JSON, atomic);
                              #   the dataset itself is never written, so a read-only one works
  token: null                 # a shared secret every request must carry (Bearer or ?token=)

hydra:
  output_subdir: null         # no .hydra folder
  run:
    dir: .                    # nothing written but the audit file
