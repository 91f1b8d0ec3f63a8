# The hostile-input corpus: inputs a careless or hostile user gives sawbench, and what must happen.
#
# Each case runs one `sawbench` command in a fresh copy of a small campaign (push, rotation,
# velocity + energy; controllers a and b; two push trials recorded) and checks the exit code,
# a fragment of the message (stderr and stdout together, case-insensitive) and that the
# campaign's own files (the records in store.sqlite, campaign.yaml, schedule.csv, results.csv)
# are unchanged unless the case says `changes: true`. Placeholders: {inputs}
# (tests/hostile/inputs), {campaign} (the case's campaign), {work} (the case's scratch folder),
# {digits5000} (a number of 5 000 digits).
# A case runs in the test process unless `own_process: true` (a regression would hang, exhaust
# memory or need a signal): then as a `sawbench` process with a timeout and a memory limit.
# Optional setup, in this order: `setup_cmd` (a sawbench command), `setup` (a function of
# setups.py), `sql` (run on the store), `write` (files to create: path -> text), `write_bytes`,
# `edit` ([file, old, new]: the first occurrence replaced), `lines` ([file, delete|duplicate|swap,
# line, line]), `remove`, `fifo` / `device_link` / `sparse` (a FIFO, a symlink to /dev/zero, a
# sparse file of N MiB), `rows` ([file, n, "header|row with {i}"]: a generated CSV).
# Optional checks: `absent` (text the output must not hold), `keeps_file`, `keeps_text`
# ([file, text]), `records` (how many records the store file holds afterwards), `csv_cells`
# ([file, rows, columns]: how the CSV written reads back).
# Run: python tests/hostile/run_corpus.py   (prints each case and the counts)

# -- protocol YAML --------------------------------------------------------------------------
- id: yaml-alias-bomb
  own_process: true
  cmd: validate {inputs}/alias_bomb.yaml
  exit: 2
  message: alias bomb
- id: yaml-alias-bomb-plan
  own_process: true
  cmd: plan {inputs}/alias_bomb.yaml -c a --out {work}/c
  exit: 2
  message: alias bomb
- id: yaml-self-alias
  own_process: true
  cmd: validate {inputs}/self_alias.yaml
  exit: 2
  message: contains itself
- id: yaml-5000-deep
  own_process: true
  cmd: validate {inputs}/deep_nesting.yaml
  exit: 2
  message: nested deeper than 64
- id: yaml-200-deep-mapping
  own_process: true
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
  own_process: true
  cmd: validate {inputs}/huge_grid.yaml
  exit: 2
  message: 400,000,000 trials
- id: yaml-huge-grid-plan
  own_process: true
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
  own_process: true
  fifo: protocol.yaml
  cmd: validate {work}/protocol.yaml
  exit: 2
  message: not a regular file
- id: yaml-dev-zero
  own_process: true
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
  own_process: true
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
  own_process: true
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

# -- stores that must not be destroyed, mixed or silently written ----------------------------------
- id: store-foreign-wal-status
  setup: foreign_wal
  cmd: status {campaign}
  exit: 0
  message: does not belong to this store
- id: store-foreign-wal-history
  setup: foreign_wal
  cmd: history {campaign} push-a-+x-79N-200ms-r1
  exit: 0
  message: does not belong to this store
- id: store-foreign-wal-report
  setup: foreign_wal
  cmd: report {campaign} --out {work}/r
  exit: 0
  message: ignored, never applied
- id: store-foreign-wal-record-moves-it-aside
  setup: foreign_wal
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 0
  changes: true
  records: 3
  message: moved aside to store.sqlite-wal.foreign-
- id: store-backup-beside-a-later-wal
  setup: backup_beside_wal
  cmd: status {campaign}
  exit: 0
  message: does not belong to this store
- id: store-backup-beside-a-later-wal-record
  setup: backup_beside_wal
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 0
  changes: true
  records: 3
  message: moved aside
- id: store-crashed-writer-wal-is-read
  setup: crashed_writer
  cmd: status {campaign}
  exit: 0
  message: "push: 3 of 8 done"
- id: store-crashed-writer-wal-is-kept-by-the-next-record
  setup: crashed_writer
  cmd: record {campaign} --trial push-b-+x-79N-200ms-r1 --set fell=no
  exit: 0
  changes: true
  records: 4
  message: recorded push-b-+x-79N-200ms-r1
- id: store-linked-from-another-campaign-record
  setup: linked_store
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 2
  message: this store belongs to campaign
- id: store-linked-from-another-campaign-status
  setup: linked_store
  cmd: status {campaign}
  exit: 2
  message: was it copied or linked from another campaign folder
- id: store-current-table-damaged-status
  sql: UPDATE current SET fields = 'garbage'
  cmd: status {campaign}
  exit: 0
  message: the current table (a summary of the records) is damaged
- id: store-current-table-damaged-record
  sql: UPDATE current SET fields = '[1, 2]'
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 0
  changes: true
  records: 3
  message: recorded push-a-+x-79N-400ms-r1
- id: store-current-table-wrong-columns
  sql: "DROP TABLE current; CREATE TABLE current (a, b)"
  cmd: status {campaign}
  exit: 0
  message: "push: 2 of 8 done"
- id: store-records-without-payload-record
  sql: ALTER TABLE records DROP COLUMN payload
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 2
  message: the records table has no payload column
- id: store-records-without-payload-status
  sql: ALTER TABLE records DROP COLUMN payload
  cmd: status {campaign}
  exit: 2
  message: the records table has no payload column
- id: store-not-sawbench-never-switched-to-wal
  setup: foreign_database
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 2
  message: not a sawbench store

# -- plan --force and the campaign folder checked on load ------------------------------------------
- id: plan-force-over-a-filled-results-csv
  setup: filled_results
  cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2 --force
  exit: 2
  message: results.csv has 2 filled row(s)
  keeps_text: ["{work}/c2/results.csv", "rope slack"]
- id: plan-force-over-a-changed-sheet
  setup_cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2
  edit: ["{work}/c2/sheets/push-a.html", "</body>", "<p>signed: sam</p></body>"]
  cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2 --force
  exit: 2
  message: changed since they were planned
  keeps_text: ["{work}/c2/sheets/push-a.html", "signed: sam"]
- id: plan-force-over-a-pending-wal
  setup_cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2
  write: {"{work}/c2/store.sqlite-wal": "a log of changes not yet in the store"}
  cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2 --force
  exit: 2
  message: store.sqlite-wal holds changes
  keeps_file: "{work}/c2/store.sqlite-wal"
- id: plan-force-over-serve-secrets
  setup_cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2
  write: {"{work}/c2/.sawbench-serve.json": "{\"token\": \"0123456789abcdef\"}\n"}
  cmd: plan {inputs}/good_push.yaml -c a --out {work}/c2 --force
  exit: 2
  message: .sawbench-serve.json
  keeps_file: "{work}/c2/.sawbench-serve.json"
- id: plan-max-trials-a-billion
  own_process: true
  cmd: plan {inputs}/huge_grid.yaml -c a -c b --out {work}/c --max-trials 1000000000
  exit: 2
  message: more than sawbench can plan
- id: schedule-force-edited
  edit: ["{campaign}/schedule.csv", ",+x,79,", ",+x,80,"]
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no
  exit: 2
  message: "force_n is '80', planned '79'"
- id: schedule-row-deleted
  lines: ["{campaign}/schedule.csv", delete, 3]
  cmd: status {campaign}
  exit: 2
  message: is missing
- id: schedule-row-duplicated
  lines: ["{campaign}/schedule.csv", duplicate, 3]
  cmd: status {campaign}
  exit: 2
  message: schedule.csv was changed after planning
- id: schedule-rows-swapped
  lines: ["{campaign}/schedule.csv", swap, 2, 3]
  cmd: history {campaign} push-a-+x-79N-200ms-r1
  exit: 2
  message: schedule.csv was changed after planning
- id: schedule-controller-edited
  edit: ["{campaign}/schedule.csv", ",push,a,1,", ",push,b,1,"]
  cmd: export {campaign} --out {work}/x.csv
  exit: 2
  message: "controller is 'b', planned 'a'"
- id: schedule-stop-rule-edited
  edit: ["{campaign}/schedule.csv", "first_failure", "none"]
  cmd: record {campaign} --import {inputs}/csv_decimal_comma.csv
  exit: 2
  message: "stop_rule is 'none', planned 'first_failure'"
- id: schedule-duration-edited
  edit: ["{campaign}/schedule.csv", ",200,", ",300,"]
  cmd: report {campaign} --out {work}/r
  exit: 0
  message: "warning: "
- id: protocol-edited-in-campaign-yaml
  edit: ["{campaign}/campaign.yaml", "trials_per_condition: 2", "trials_per_condition: 3"]
  cmd: status {campaign}
  exit: 2
  message: protocol 'push' was changed after planning
- id: protocol-edited-in-campaign-yaml-report
  edit: ["{campaign}/campaign.yaml", "trials_per_condition: 2", "trials_per_condition: 3"]
  cmd: report {campaign} --out {work}/r
  exit: 0
  message: was changed after planning

# -- exports and the files every writing command protects ------------------------------------------
- id: export-over-serve-secrets
  setup: serve_secrets
  cmd: export {campaign} --out {campaign}/.sawbench-serve.json --overwrite
  exit: 2
  message: sawbench never writes over it
- id: schema-over-serve-secrets
  setup: serve_secrets
  cmd: schema --out {campaign}/.sawbench-serve.json --overwrite
  exit: 2
  message: sawbench never writes over it
- id: export-over-the-wal
  cmd: export {campaign} --out {campaign}/store.sqlite-wal --overwrite
  exit: 2
  message: sawbench never writes over it
- id: export-a-note-with-a-carriage-return
  setup_cmd: "record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set \"notes=a\rb\n=1+1\""
  cmd: export {campaign} --out {work}/x.csv
  exit: 0
  message: wrote
  csv_cells: ["{work}/x.csv", 48, 53]

# -- text printed as text, numbers read one way ----------------------------------------------------
- id: history-markup-in-a-note
  setup_cmd: "record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set \"notes=[/] [link=http://x.example]click[/link]\" --operator \"[bold]sam[/]\""
  cmd: history {campaign} push-a-+x-79N-400ms-r1
  exit: 0
  message: "[bold]sam[/]"
- id: status-after-markup-in-a-note
  setup_cmd: "record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set \"notes=[/]\""
  cmd: status {campaign}
  exit: 0
  message: "push: 3 of 8 done"
- id: yaml-integer-of-5000-digits-validate
  write: {"{work}/p.yaml": "test: push\nname: p\ndirections: ['+x']\nforces: [{force_n: {digits5000}}]\ndurations_ms: [200]\n"}
  cmd: validate {work}/p.yaml
  exit: 2
  message: a number of 5,000 characters
- id: yaml-integer-of-5000-digits-plan
  write: {"{work}/p.yaml": "test: push\nname: p\ndirections: ['+x']\nforces: [{force_n: {digits5000}}]\ndurations_ms: [200]\n"}
  cmd: plan {work}/p.yaml -c a --out {work}/c
  exit: 2
  message: a number of 5,000 characters
  absent: "1111111111111111111111111111111111111111111111111111111111111111"
- id: set-a-number-of-5000-digits
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set steps_taken={digits5000}
  exit: 2
  message: is too long for a number
  absent: "1111111111111111111111111111111111111111111111111111111111111111"
- id: set-a-european-thousands-dot
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set measured_force_n=1.200
  exit: 2
  message: type 1.2 or 1200
- id: set-a-space-grouped-number
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set "measured_force_n=1 200"
  exit: 2
  message: type 1200
- id: set-arabic-indic-digits
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set steps_taken=١٢
  exit: 2
  message: digits other than 0-9
- id: set-full-width-digits
  cmd: record {campaign} --trial push-a-+x-79N-400ms-r1 --set fell=no --set steps_taken=１２
  exit: 2
  message: digits other than 0-9
- id: set-a-dot-the-limits-decide
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=9.620
  exit: 0
  changes: true
  message: recorded velocity-a-1mps-0mps-10s-r1
- id: import-a-european-thousands-dot
  write: {"{work}/r.csv": "trial_id,fell,measured_force_n\npush-a-+x-79N-400ms-r1,no,1.200\n"}
  cmd: record {campaign} --import {work}/r.csv
  exit: 2
  message: ambiguous
- id: import-a-blank-template
  cmd: record {campaign} --import {campaign}/results.csv
  exit: 0
  message: no row is filled in

# -- bounded work ----------------------------------------------------------------------------------
- id: log-pickle-of-shared-nested-lists
  own_process: true
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/shared_lists/logdata_part0.pkl
  exit: 2
  message: non-numeric value
- id: log-pickle-hashing-a-shared-tuple
  own_process: true
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/shared_tuple_key
  exit: 2
  message: of CPU time
- id: log-pickle-asking-for-gigabytes
  own_process: true
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {inputs}/huge_array/logdata_part0.pkl
  exit: 2
  message: not a readable roadrunner log pickle
- id: log-sparse-bag
  own_process: true
  sparse: [walk.bag, 2048]
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {work}/walk.bag
  exit: 2
  message: "starts with zeros"
- id: log-sparse-mcap
  own_process: true
  sparse: [walk.mcap, 2048]
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {work}/walk.mcap
  exit: 2
  message: "starts with zeros"
- id: log-sparse-csv
  own_process: true
  sparse: [walk.csv, 2048]
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {work}/walk.csv
  exit: 2
  message: larger than the limit for a log read into memory
- id: log-csv-without-line-breaks
  own_process: true
  sparse: [walk.csv, 200]
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {work}/walk.csv
  exit: 2
  message: the first line is longer than
- id: log-overflow-names-the-file
  rows: [over.csv, 1001, "time_s,command,m1.torque_nm,m1.velocity_rad_s|{i}e-2,walk,1e308,1e308"]
  cmd: record {campaign} --trial velocity-a-1mps-0mps-10s-r1 --set distance_m=10 --log {work}/over.csv --window 1:9
  exit: 2
  message: "over.csv: "
- id: import-a-million-unknown-trials
  own_process: true
  rows: [r.csv, 1000000, "trial_id,fell|push-z-+x-{i}N-200ms-r1,no"]
  cmd: record {campaign} --import {work}/r.csv
  exit: 2
  message: 999,950 more row(s) name trials this campaign does not plan
