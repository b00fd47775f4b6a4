workspace: [210, 150, 120]
pairs: []
