test: push
name: '[/x]'
forces: [{force_n: 79}]
durations_ms: [200]
