test: push
name: push
directions: ['+x']
forces: [{force_n: 79}]
durations_ms: [200, 400]
trials_per_condition: 2
