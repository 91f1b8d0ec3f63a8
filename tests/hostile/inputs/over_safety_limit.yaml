test: push
forces: [{force_n: 500}]
durations_ms: [500]
