"""A neat-python population as plain data (JSON-ready lists, dicts, numbers and strings), and back.

Checkpoints hold data, never code: this replaces pickling ``neat.Population``. What is written is
everything the next generations read: the genomes (each gene's key, innovation and attributes, in
dict insertion order, which neat-python's random choices iterate), the species (members,
representative, fitness history), the genome, species and node counters, the innovation tracker,
the generation, the best genome and Python's ``random`` state. Genomes shared between the
population, the species and ``best_genome`` are written once and shared again on load, as
neat-python's fitness assignment relies on.

neat-python's own pickling (``DefaultGenomeConfig`` and ``DefaultSpeciesSet.__getstate__``) takes
one id from the node and the species counters each time it runs, and runs were checkpointed that
way every generation; :func:`population_state` takes the same ids, so runs breed exactly as they
did (node ids feed a ``set`` that neat-python draws from). Like the pickle, it stores the id it
took: the runner snapshots a restored population once before breeding, which takes that id again,
so a resumed run continues with the ids of an uninterrupted one.
"""

from __future__ import annotations

import itertools
import random

import neat
from neat.species import Species

FORMAT = "neuroarm-neat-population-1"


def _take_counter(obj, attr: str, consume: bool) -> int | None:
    """The next value of the ``itertools.count`` at ``obj.attr`` (``None`` if unset); with
    ``consume`` that id is used up, as neat-python's pickling did."""
    counter = getattr(obj, attr)
    if counter is None:
        return None
    value = next(counter)
    if not consume:
        setattr(obj, attr, itertools.count(value))  # put the peeked id back
    return value


def _gene_dict(gene) -> dict:
    d = {"key": list(gene.key) if isinstance(gene.key, tuple) else gene.key}
    if hasattr(gene, "innovation"):
        d["innovation"] = gene.innovation
    d.update({a.name: getattr(gene, a.name) for a in type(gene)._gene_attributes})
    return d


def _genome_dict(genome) -> dict:
    return {"key": genome.key, "fitness": genome.fitness,
            "nodes": [_gene_dict(g) for g in genome.nodes.values()],
            "connections": [_gene_dict(g) for g in genome.connections.values()]}


def _genome_from(d: dict, config: neat.Config):
    gc = config.genome_config
    genome = config.genome_type(d["key"])
    genome.fitness = d["fitness"]
    for n in d["nodes"]:
        gene = gc.node_gene_type(n["key"])
        for a in gc.node_gene_type._gene_attributes:
            setattr(gene, a.name, n[a.name])
        genome.nodes[gene.key] = gene
    for c in d["connections"]:
        gene = gc.connection_gene_type(tuple(c["key"]), innovation=c["innovation"])
        for a in gc.connection_gene_type._gene_attributes:
            setattr(gene, a.name, c[a.name])
        genome.connections[gene.key] = gene
    return genome


def population_state(pop: neat.Population) -> dict:
    """``pop`` and the global ``random`` state as JSON-ready data (takes the ids pickling took)."""
    table: list = []
    index: dict[int, int] = {}

    def ref(genome) -> int | None:
        if genome is None:
            return None
        if id(genome) not in index:
            index[id(genome)] = len(table)
            table.append(genome)
        return index[id(genome)]

    population = [[gid, ref(g)] for gid, g in pop.population.items()]
    species = [{"key": s.key, "created": s.created, "last_improved": s.last_improved,
                "representative": ref(s.representative), "members": [[gid, ref(g)] for gid, g in s.members.items()],
                "fitness": s.fitness, "adjusted_fitness": s.adjusted_fitness, "fitness_history": list(s.fitness_history)}
               for s in pop.species.species.values()]
    best = ref(pop.best_genome)
    repro, tracker = pop.reproduction, pop.reproduction.innovation_tracker
    version, internal, gauss_next = random.getstate()
    return {
        "format": FORMAT, "generation": pop.generation, "population": population, "best_genome": best,
        "species": species, "genome_to_species": [[g, s] for g, s in pop.species.genome_to_species.items()],
        "species_next_key": _take_counter(pop.species, "indexer", consume=True),
        "node_next_key": _take_counter(pop.config.genome_config, "node_indexer", consume=True),
        "genome_next_key": _take_counter(repro, "genome_indexer", consume=False),
        "ancestors": [[g, list(p)] for g, p in repro.ancestors.items()],
        "innovation": {"global_counter": tracker.global_counter,
                       "generation": [[*k, v] for k, v in tracker.generation_innovations.items()]},
        "random": [version, list(internal), gauss_next],
        "genomes": [_genome_dict(g) for g in table],
    }


def _counter(value: int | None):
    return None if value is None else itertools.count(value)


def restore_population(pop: neat.Population, state: dict) -> None:
    """Make ``pop`` (built from the same config) the population of ``state``; sets ``random``'s state."""
    if state.get("format") != FORMAT:
        raise ValueError(f"NEAT state format {state.get('format')!r}, expected {FORMAT!r}")
    config = pop.config
    genomes = [_genome_from(d, config) for d in state["genomes"]]
    pop.population = {gid: genomes[i] for gid, i in state["population"]}
    pop.generation = state["generation"]
    pop.best_genome = None if state["best_genome"] is None else genomes[state["best_genome"]]
    species_set = pop.species
    species_set.species = {}
    for s in state["species"]:
        sp = Species(s["key"], s["created"])
        sp.last_improved, sp.fitness, sp.adjusted_fitness = s["last_improved"], s["fitness"], s["adjusted_fitness"]
        sp.fitness_history = list(s["fitness_history"])
        sp.update(None if s["representative"] is None else genomes[s["representative"]],
                  {gid: genomes[i] for gid, i in s["members"]})
        species_set.species[sp.key] = sp
    species_set.genome_to_species = {g: s for g, s in state["genome_to_species"]}
    species_set.indexer = _counter(state["species_next_key"])
    repro = pop.reproduction
    repro.genome_indexer = _counter(state["genome_next_key"])
    repro.ancestors = {g: tuple(p) for g, p in state["ancestors"]}
    tracker = repro.innovation_tracker
    tracker.global_counter = state["innovation"]["global_counter"]
    tracker.generation_innovations = {(i, o, t): n for i, o, t, n in state["innovation"]["generation"]}
    config.genome_config.innovation_tracker = tracker
    config.genome_config.node_indexer = _counter(state["node_next_key"])
    version, internal, gauss_next = state["random"]
    random.setstate((version, tuple(internal), gauss_next))
