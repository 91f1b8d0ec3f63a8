test: push
forces: [{force_n: 79}
durations_ms: [200]
