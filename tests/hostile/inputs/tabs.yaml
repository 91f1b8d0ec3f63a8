test: push
	forces: [{force_n: 79}]
