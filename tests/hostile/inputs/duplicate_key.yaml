test: push
forces: [{force_n: 79}]
durations_ms: [200]
forces: [{force_n: 90}]
