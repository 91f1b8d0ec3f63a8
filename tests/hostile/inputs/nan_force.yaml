test: push
forces: [{force_n: .nan}]
durations_ms: [200]
