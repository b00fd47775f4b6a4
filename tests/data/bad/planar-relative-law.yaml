name: table-1
workspace: [210, 150, 120]
pairs:
  - uav:      {position: [30, 20, 100], radius: 1}
    platform: {position: [30, 20, 10],  radius: 4}
    target:   {position: [200, 130, 10], radius: 3}
  - uav:      {position: [10, 100, 100], radius: 1}
    platform: {position: [20, 100, 10],  radius: 4}
    target:   {position: [200, 40, 10],  radius: 3}
obstacles:
  - {center: [150, 100, 21], radius: 20}
  - {center: [80, 80, 21], radius: 20}
platform_motion: planar
simulation: {law: relative}
