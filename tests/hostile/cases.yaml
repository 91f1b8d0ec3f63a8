# The hostile-input corpus: inputs a careless or hostile user gives sawbench, and what must happen.
#
# Each case runs one `sawbench` command in a fresh copy of a small campaign (push, rotation,
# velocity + energy; controllers a and b; two push trials recorded) and checks the exit code,
# a fragment of the message (stderr and stdout together, case-insensitive) and that the
# campaign's own files (store records, campaign.yaml, schedule.csv, results.csv) are unchanged
# unless the case says `changes: true`. Placeholders: {inputs} (tests/hostile/inputs),
# {campaign} (the case's campaign), {work} (the case's scratch folder).
# Optional setup: `sql` (run on the store first), `write` (files to create: path -> text),
# `fifo` / `device_link` / `sparse` (a FIFO, a symlink to /dev/zero, a sparse file of N MiB).
# Run: python tests/hostile/run_corpus.py   (prints each case and the counts)

# -- protocol YAML --------------------------------------------------------------------------
- id: yaml-alias-bomb
  cmd: validate {inputs}/alias_bomb.yaml
  exit: 2
  message: alias bomb
- id: yaml-alias-bomb-plan
  cmd: plan {inputs}/alias_bomb.yaml -c a --out {work}/c
  exit: 2
  message: alias bomb
- id: yaml-self-alias
  cmd: validate {inputs}/self_alias.yaml
  exit: 2
  message: contains itself
- id: yaml-5000-deep
  cmd: validate {inputs}/deep_nesting.yaml
  exit: 2
  message: nested deeper than 64
- id: yaml-200-deep-mapping
  cmd: validate {inputs}/deep_mapping.yaml
  exit: 2
  message: nested deeper than 64
- id: yaml-not-utf8
  cmd: validate {inputs}/not_utf8.yaml
  exit: 2
  message: not UTF-8
- id: yaml-binary
  cmd: validate {inputs}/binary.yaml
  exit: 2
  message: binary.yaml
- id: yaml-empty
  cmd: validate {inputs}/empty.yaml
  exit: 2
  message: expected a mapping
- id: yaml-top-level-list
  cmd: validate {inputs}/top_level_list.yaml
  exit: 2
  message: expected a mapping
- id: yaml-tab-indent
  cmd: validate {inputs}/tabs.yaml
  exit: 2
  message: "tabs.yaml:2: YAML syntax error"
- id: yaml-duplicate-key
  cmd: validate {inputs}/duplicate_key.yaml
  exit: 2
  message: given twice
- id: yaml-unclosed-bracket
  cmd: validate {inputs}/unclosed_bracket.yaml
  exit: 2
  message: "unclosed_bracket.yaml:2"
- id: yaml-python-tag
  cmd: validate {inputs}/python_tag.yaml
  exit: 2
  message: could not determine a constructor
- id: yaml-huge-grid-validate
  cmd: validate {inputs}/huge_grid.yaml
  exit: 2
  message: 400,000,000 trials
- id: yaml-huge-grid-plan
  cmd: plan {inputs}/huge_grid.yaml -c a -c b --out {work}/c
  exit: 2
  message: --max-trials
- id: yaml-bool-repeats
  cmd: validate {inputs}/bool_repeats.yaml
  exit: 2
  message: trials_per_condition
- id: yaml-over-safety-limit
  cmd: validate {inputs}/over_safety_limit.yaml
  exit: 2
  message: exceeds the safety limit
- id: yaml-unknown-field
  cmd: validate {inputs}/unknown_field.yaml
  exit: 2
  message: "unknown_field.yaml:4: repeats: unknown field"
- id: yaml-unknown-test
  cmd: validate {inputs}/unknown_test.yaml
  exit: 2
  message: expected one of
- id: yaml-markup-in-name
  cmd: validate {inputs}/markup_name.yaml
  exit: 2
  message: "[/x]"
- id: yaml-nan-force
  cmd: validate {inputs}/nan_force.yaml
  exit: 2
  message: force_n
- id: yaml-deg-per-s
  cmd: validate {inputs}/deg_per_s.yaml
  exit: 2
  message: is it in deg/s
- id: yaml-fifo
  fifo: protocol.yaml
  cmd: validate {work}/protocol.yaml
  exit: 2
  message: not a regular file
- id: yaml-dev-zero
  device_link: protocol.yaml
  cmd: validate {work}/protocol.yaml
  exit: 2
  message: not a regular file
- id: yaml-folder
  cmd: validate {inputs}
  exit: 2
  message: is a folder
- id: yaml-missing
  cmd: validate {work}/nothing.yaml
  exit: 2
  message: no such file
- id: yaml-too-large
  sparse: [protocol.yaml, 60]
  cmd: validate {work}/protocol.yaml
  exit: 2
  message: larger than the limit
- id: yaml-good
  cmd: validate {inputs}/good_push.yaml
  exit: 0
  message: 4 trials per controller

# -- planning and the guards on what commands write -------------------------------------------
- id: plan-markup-controller
  cmd: plan {inputs}/good_push.yaml -c "[/x]" --out {work}/c
  exit: 2
  message: controller name '[/x]'
- id: plan-over-existing
  cmd: plan {inputs}/good_push.yaml -c a --out {campaign}
  exit: 2
  message: use --force
- id: plan-force-over-records
  cmd: plan {inputs}/good_push.yaml -c a --out {campaign} --force
  exit: 2
  message: holds 2 recorded trial version(s)
- id: plan-force-over-foreign-files
  setup_cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2
  write: {"{work}/c2/my_lab_notes.txt": "do not lose this\n"}
  cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2 --force
  exit: 2
  message: my_lab_notes.txt
  keeps_file: "{work}/c2/my_lab_notes.txt"
- id: plan-force-over-a-non-campaign
  write: {"{work}/c3/photo.jpg": "jpeg\n"}
  cmd: plan {inputs}/good_push.yaml -c a --out {work}/c3 --force
  exit: 2
  message: not a campaign folder
  keeps_file: "{work}/c3/photo.jpg"
- id: export-over-store
  cmd: export {campaign} --out {campaign}/store.sqlite --overwrite
  exit: 2
  message: sawbench never writes over it
- id: export-over-results
  cmd: export {campaign} --out {campaign}/results.csv --overwrite
  exit: 2
  message: sawbench never writes over it
- id: schema-over-campaign-yaml
  cmd: schema --out {campaign}/campaign.yaml --overwrite
  exit: 2
  message: sawbench never writes over it
- id: export-over-a-file
  write: {"{work}/mine.csv": "my data\n"}
  cmd: export {campaign} --out {work}/mine.csv
  exit: 2
  message: pass --overwrite

# -- results CSV imports ----------------------------------------------------------------------
- id: import-not-utf8
  cmd: record {campaign} --import {inputs}/csv_not_utf8.csv
  exit: 2
  message: "csv_not_utf8.csv:3: not UTF-8"
- id: import-broken-quote
  cmd: record {campaign} --import {inputs}/csv_broken_quote.csv
  exit: 2
  message: "line 2: not a readable CSV file"
- id: import-oversized-field
  cmd: record {campaign} --import {inputs}/csv_huge_field.csv
  exit: 2
  message: "line 3: not a readable CSV file: field larger than field limit"
- id: import-unknown-column
  cmd: record {campaign} --import {inputs}/csv_unknown_column.csv
  exit: 2
  message: unknown column(s) weather
- id: import-repeated-column
  cmd: record {campaign} --import {inputs}/csv_repeated_column.csv
  exit: 2
  message: appear more than once
- id: import-no-header
  cmd: record {campaign} --import {inputs}/csv_no_header.csv
  exit: 2
  message: expected a header with a trial_id column
- id: import-unknown-trial
  cmd: record {campaign} --import {inputs}/csv_unknown_trial.csv
  exit: 2
  message: push-a-+x-999N-200ms-r1
- id: import-thousands-separator
  cmd: record {campaign} --import {inputs}/csv_thousands.csv
  exit: 2
  message: "1,200"
- id: import-underscore-number
  cmd: record {campaign} --import {inputs}/csv_underscore.csv
  exit: 2
  message: "1_0"
- id: import-inf
  cmd: record {campaign} --import {inputs}/csv_inf.csv
  exit: 2
  message: inf
- id: import-fell-maybe
  cmd: record {campaign} --import {inputs}/csv_fell_maybe.csv
  exit: 2
  message: maybe
- id: import-extra-cells
  cmd: record {campaign} --import {inputs}/csv_extra_cells.csv
  exit: 2
  message: more cells than columns
- id: import-markup
  cmd: record {campaign} --import {inputs}/csv_markup.csv
  exit: 2
  message: "[/x]"
- id: import-fifo
  fifo: results.csv
  cmd: record {campaign} --import {work}/results.csv
  exit: 2
  message: not a regular file
- id: import-too-large
  sparse: [results.csv, 80]
  cmd: record {campaign} --import {work}/results.csv
  exit: 2
  message: larger than the limit
- id: import-decimal-comma-works
  cmd: record {campaign} --import {inputs}/csv_decimal_comma.csv
  exit: 0
  changes: true
  message: imported 1
- id: import-formula-kept-as-text
  cmd: record {campaign} --import {inputs}/csv_formula.csv
  exit: 0
  changes: true
  message: imported 1

# -- single records and logs ------------------------------------------------------------------
- id: record-unknown-trial
  cmd: record {campaign} --trial push-z-+x-79N-200ms-r1 --set fell=no
  exit: 2
  message: push-z-+x-79N-200ms-r1
- id: record-markup-value
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set "fell=[/x]"
  exit: 2
  message: "[/x]"
- id: record-unknown-field
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fel=no
  exit: 2
  message: fel
- id: record-correction-without-reason
  cmd: record {campaign} --trial push-a-+x-79N-200ms-r1 --set fell=yes
  exit: 2
  message: a correction needs --reason
- id: log-in-millinewton-metres
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/log_mnm.csv --window 0:10
  exit: 2
  message: suspicious
- id: log-time-not-increasing
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/log_not_increasing.csv
  exit: 2
  message: increasing
- id: log-text-cell
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/log_text_cell.csv
  exit: 2
  message: abc
- id: log-empty
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/log_empty.csv
  exit: 2
  message: log_empty.csv
- id: log-truncated-mcap
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/truncated.mcap
  exit: 2
  message: truncated or corrupt
- id: log-fifo
  fifo: walk.csv
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {work}/walk.csv
  exit: 2
  message: not a regular file

# -- damaged campaigns and stores -------------------------------------------------------------
- id: store-payload-not-json
  sql: UPDATE records SET payload = 'not json' WHERE seq = 1
  cmd: history {campaign} push-a-+x-79N-200ms-r1
  exit: 2
  message: damaged store
- id: store-payload-not-a-record
  sql: "UPDATE records SET payload = '{\"a\": 1}' WHERE seq = 1"
  cmd: history {campaign} push-a-+x-79N-200ms-r1
  exit: 2
  message: not a valid record
- id: store-schema-version-text
  sql: UPDATE meta SET value = 'abc' WHERE key = 'schema_version'
  cmd: status {campaign}
  exit: 2
  message: meta.schema_version
- id: store-schema-version-newer
  sql: UPDATE meta SET value = '99' WHERE key = 'schema_version'
  cmd: report {campaign} --out {work}/r
  exit: 2
  message: newer than this sawbench
- id: store-no-records-table
  sql: DROP TABLE records
  cmd: export {campaign} --out {work}/x.csv
  exit: 2
  message: no records table
- id: store-no-meta-table
  sql: DROP TABLE meta
  cmd: status {campaign}
  exit: 2
  message: not a sawbench store
- id: store-no-current-table-works
  sql: DROP TABLE current
  cmd: status {campaign}
  exit: 0
  message: push
- id: store-garbage
  write: {"{campaign}/store.sqlite": "this is not a database, just text\n"}
  cmd: status {campaign}
  exit: 2
  message: not a sawbench store
- id: store-missing
  remove: "{campaign}/store.sqlite"
  cmd: status {campaign}
  exit: 2
  message: no record store here
- id: campaign-yaml-not-utf8
  write_bytes: {"{campaign}/campaign.yaml": "ff fe 00 61"}
  cmd: status {campaign}
  exit: 2
  message: not UTF-8
- id: campaign-yaml-alias
  write: {"{campaign}/campaign.yaml": "&a [*a]\n"}
  cmd: report {campaign} --out {work}/r
  exit: 2
  message: contains itself
- id: campaign-yaml-fields-missing
  write: {"{campaign}/campaign.yaml": "campaign_id: x\n"}
  cmd: status {campaign}
  exit: 2
  message: not a campaign description
- id: schedule-bad-cell
  edit: ["{campaign}/schedule.csv", ",1,", ",one,"]
  cmd: status {campaign}
  exit: 2
  message: "schedule.csv:"
- id: not-a-campaign
  cmd: status {work}
  exit: 2
  message: not a campaign folder

# -- outputs and serving ------------------------------------------------------------------------
- id: report-into-a-folder-of-other-files
  write: {"{work}/r/notes.txt": "field notes\n"}
  cmd: report {campaign} --out {work}/r
  exit: 2
  message: holds files a report did not write (notes.txt)
  keeps_file: "{work}/r/notes.txt"
- id: serve-short-token
  cmd: serve {campaign} --host 0.0.0.0 --token a
  exit: 2
  message: "--token: expected at least 16"
