"""The NEAT driving paper's population generation schemes as neat-python reproduction plug-ins.

Both rank the whole population by fitness (rank 0 the fittest; ties by genome key) and
fill the next generation with exactly ``pop_size`` genomes; the ``elitism`` fittest are
carried over unchanged (same key). Speciation still runs after them (it only groups;
these schemes do not share fitness within species). They use neat-python's global
``random``, like its own reproduction, so a seeded run repeats.

``PurgeReproduction`` ("purging the weak", the NEAT driving paper's §4.6.1, after GNS): half of the
population survives, drawn without replacement with weights proportional to
``pop_size - rank``; the survivors, fittest first, each mate with a less fit survivor
drawn with weights proportional to ``pop_size - rank`` (the weakest survivor mates with
a less fit non-survivor, or clones itself), as many rounds as it takes to fill the
generation (each survivor mates about twice); a child mutates with probability
``min_mutation + (1 - min_mutation) * rank_of_first_parent / (pop_size - 1)``.

``NoPurgeReproduction`` ("no purging", §4.6.2): no individual is removed; each non-elite
individual of rank r draws n in [0, 1]: below ``p_c(r)`` it is crossed with the next
ranked individual (r + 1; the last with r - 1), below ``p_c(r) + p_m(r)`` it is a mutated
copy, else a clone; ``p_c`` falls and ``p_m`` rises with rank:
``p_c(r) = crossover_max * (1 - r / (pop_size - 1))``,
``p_m(r) = mutation_max * r / (pop_size - 1)``, with ``crossover_max + mutation_max <= 1``.
"""

from __future__ import annotations

import random

from neat.config import ConfigParameter, DefaultClassConfig
from neat.reproduction import DefaultReproduction


def _ranked(species) -> list:
    members = [(gid, g) for s in species.species.values() for gid, g in s.members.items()]
    members.sort(key=lambda x: (-x[1].fitness, x[0]))
    return members


def _weighted_pick(items: list, weights: list[float]):
    total = sum(weights)
    x = random.random() * total
    acc = 0.0
    for item, w in zip(items, weights):
        acc += w
        if x < acc:
            return item
    return items[-1]


class _RankedReproduction(DefaultReproduction):
    """Shared plumbing: keys, ancestors, the innovation tracker, species bookkeeping."""

    def _child(self, config, parent1, parent2, mutate: bool):
        gid = next(self.genome_indexer)
        child = config.genome_type(gid)
        child.configure_crossover(parent1[1], parent2[1], config.genome_config)
        if mutate:
            child.mutate(config.genome_config)
        self.ancestors[gid] = (parent1[0], parent2[0])
        return gid, child

    def _start(self, config, species):
        config.genome_config.innovation_tracker = self.innovation_tracker
        self.innovation_tracker.reset_generation()
        ranked = _ranked(species)
        for s in species.species.values():  # speciation refills them from their representatives
            s.members = {}
        elite = ranked[:self.reproduction_config.elitism]
        return ranked, dict(elite)


class PurgeReproduction(_RankedReproduction):
    @classmethod
    def parse_config(cls, param_dict):
        return DefaultClassConfig(param_dict, [ConfigParameter("elitism", int, 1),
                                               ConfigParameter("min_mutation", float, 0.1)], "PurgeReproduction")

    def reproduce(self, config, species, pop_size, generation):
        ranked, new = self._start(config, species)
        n = len(ranked)
        rank = {gid: r for r, (gid, _) in enumerate(ranked)}
        pool = list(ranked)
        survivors = []
        for _ in range(max(1, n // 2)):  # rank-weighted survival, without replacement
            pick = _weighted_pick(pool, [n - rank[gid] for gid, _ in pool])
            survivors.append(pick)
            pool.remove(pick)
        survivors.sort(key=lambda x: rank[x[0]])
        mm = self.reproduction_config.min_mutation
        while len(new) < pop_size:
            for i, first in enumerate(survivors):
                if len(new) >= pop_size:
                    break
                weaker = survivors[i + 1:] or [m for m in ranked if rank[m[0]] > rank[first[0]]] or [first]
                second = _weighted_pick(weaker, [n - rank[gid] for gid, _ in weaker])
                p_mut = mm + (1.0 - mm) * rank[first[0]] / max(n - 1, 1)
                gid, child = self._child(config, first, second, random.random() < p_mut)
                new[gid] = child
        return new


class NoPurgeReproduction(_RankedReproduction):
    @classmethod
    def parse_config(cls, param_dict):
        cfg = DefaultClassConfig(param_dict, [ConfigParameter("elitism", int, 1),
                                              ConfigParameter("crossover_max", float, 0.4),
                                              ConfigParameter("mutation_max", float, 0.6)], "NoPurgeReproduction")
        if cfg.crossover_max + cfg.mutation_max > 1.0 + 1e-12:
            raise ValueError(f"NoPurgeReproduction: crossover_max + mutation_max must be <= 1 "
                             f"(got {cfg.crossover_max} + {cfg.mutation_max})")
        return cfg

    def reproduce(self, config, species, pop_size, generation):
        ranked, new = self._start(config, species)
        n = len(ranked)
        c = self.reproduction_config
        r = 0
        while len(new) < pop_size:
            idx = r % n
            me = ranked[idx]
            r += 1
            if idx < c.elitism and me[0] in new:
                continue
            frac = idx / max(n - 1, 1)
            p_c, p_m = c.crossover_max * (1.0 - frac), c.mutation_max * frac
            x = random.random()
            if x < p_c:
                mate = ranked[idx + 1] if idx + 1 < n else ranked[max(idx - 1, 0)]
                gid, child = self._child(config, me, mate, mutate=False)
            else:
                gid, child = self._child(config, me, me, mutate=x < p_c + p_m)  # a mutated copy, or a clone
            new[gid] = child
        return new


SCHEMES = {"default": DefaultReproduction, "purge": PurgeReproduction, "nopurge": NoPurgeReproduction}
