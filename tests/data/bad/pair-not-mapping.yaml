workspace: [210, 150, 120]
pairs: [5]
