# A 20-run sweep on the fast toy-reach protocol (two-link planar arm):
# 2 algorithms x 2 initial step sizes x 5 seeds.
#   neuroarm sweep examples/sweep-toy.yaml --out runs/sweep-toy                 # here, in sequence
#   neuroarm sweep examples/sweep-toy.yaml --out runs/sweep-toy --ray auto      # on a running Ray cluster
base:
  protocol: toy-reach
  evals: 3000
  popsize: 10
grid:
  algo: [cmaes, de]
  sigma0: [0.2, 0.5]
runs: 5
compare:
  - a: {algo: cmaes, sigma0: 0.5}
    b: {algo: de, sigma0: 0.5}
  - a: {algo: cmaes, sigma0: 0.2}
    b: {algo: cmaes, sigma0: 0.5}
