#!/usr/bin/env python3
"""CleanRL-style PPO in one file, on PyTorch, over dtppo.ParallelEnv; exports a runtime blob.

The policy is the trainer's MAPPO-style `mlp` encoder (docs/MODEL.md: c = concat_k [x_k, a_k, r_k, e_k],
y = W2 GELU(W1 c + b1) + b2, residual link, tanh actor and critic heads), written here with the trainer's
tensor names, so the trained weights become a trainer checkpoint (dtppo.save_checkpoint) that
dtppo.convert turns into the blob `dtppo eval` and the firmware fly.

    PYTHONPATH=build/release/python python3 examples/ppo_mlp.py --out runs/py_ppo
    build/release/bin/dtppo eval runs/py_ppo/policy.blob --config configs/quick.yaml --maps I-0-test

Defaults: configs/quick.yaml's sim (6 Hz decisions, 1 m/s per-axis actions, 20 s episodes, random
start/goal pairs, crash semantics) on 8 copies of the empty map I-0 (4 drones each). docs/PYTHON.md
states what it reached and in how long.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import dtppo


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    p.add_argument("--config", default=os.path.join(here, "..", "configs", "quick.yaml"))
    p.add_argument("--set", action="append", default=[], help="config override key=value (repeatable)")
    p.add_argument("--map", default="I-0", help="map preset of every env (I-0: empty; I-10: 10%% pillars)")
    p.add_argument("--envs", type=int, default=8, help="envs (copies of the map, own start/goal draws)")
    p.add_argument("--updates", type=int, default=150)
    p.add_argument("--rollout-steps", type=int, default=0, help="decisions per rollout (0: one episode)")
    p.add_argument("--epochs", type=int, default=2)
    p.add_argument("--minibatches", type=int, default=12)
    p.add_argument("--lr", type=float, default=5e-4)
    p.add_argument("--gamma", type=float, default=0.96)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--clip", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.01)
    p.add_argument("--vf-coef", type=float, default=1.0)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--init-log-std", type=float, default=-0.5)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--env-threads", type=int, default=1)
    p.add_argument("--max-minutes", type=float, default=0, help="stop after this wall time (0: no limit)")
    p.add_argument("--out", default="runs/py_ppo", help="directory for checkpoint.safetensors, policy.blob, "
                   "metrics.csv")
    return p.parse_args(argv)


class MlpPolicy(nn.Module):
    """The trainer's `mlp` encoder variant with its actor and critic, parameters named as MODEL.md."""

    def __init__(self, model_cfg, init_log_std):
        super().__init__()
        self.cfg = model_cfg
        self.od = model_cfg["obs_dim"]
        self.na = 1 + model_cfg["n_neighbors"]
        self.fd = self.od + 6
        self.params = nn.ParameterDict()
        self.shapes = dict(dtppo.model_tensors(model_cfg))
        for name, shape in self.shapes.items():
            if name.startswith("pred.") or name.startswith("norm."):
                continue  # the predictor is trainer-only (zeros in the export); the normaliser is not trained
            self.params[name.replace(".", "__")] = nn.Parameter(torch.zeros(shape))
        g = math.sqrt(2)
        for w, gain in [("mlp_enc.w1", g), ("mlp_enc.w2", g), ("res.w", g), ("actor.w1", g), ("actor.w2", 0.01),
                        ("critic.w1", g), ("critic.w2", 1.0)]:
            nn.init.orthogonal_(self.p(w), gain)
        with torch.no_grad():
            self.p("actor.log_std").fill_(init_log_std)
        self.register_buffer("mean", torch.zeros(self.fd, dtype=torch.float64))
        self.register_buffer("var", torch.ones(self.fd, dtype=torch.float64))
        self.count = 0.0

    def p(self, name):
        return self.params[name.replace(".", "__")]

    def encode(self, feats):
        """feats: (M, n_agents * slot_dim) float64 env rows -> z (M, d_temporal), as the runtime computes."""
        od, na = self.od, self.na
        f = feats.view(feats.shape[0], na, -1)
        e = f[:, :, 0].clone()
        e[:, 0] = 1.0
        raw = torch.cat([f[:, :, 7:7 + od], f[:, :, 1:7]], dim=-1)  # [o_k, p_k - p_i, v_k - v_i]
        x = ((raw - self.mean) / torch.sqrt(self.var + 1e-8)).clamp(-10, 10)
        x[:, 0, od:] = 0.0
        x = x * e[:, :, None]
        a = f[:, :, 7 + od:11 + od]
        r = f[:, :, 11 + od:12 + od]
        c = torch.cat([x, a, r, e[:, :, None]], dim=-1).reshape(feats.shape[0], -1).float()
        y = F.linear(F.gelu(F.linear(c, self.p("mlp_enc.w1"), self.p("mlp_enc.b1")), approximate="tanh"),
                     self.p("mlp_enc.w2"), self.p("mlp_enc.b2"))
        if self.cfg["residual"]:
            y = y + F.linear(x[:, 0, :od].float(), self.p("res.w"), self.p("res.b"))
        return y

    def forward(self, feats):
        z = self.encode(feats)
        mu = F.linear(torch.tanh(F.linear(z, self.p("actor.w1"), self.p("actor.b1"))), self.p("actor.w2"),
                      self.p("actor.b2"))
        v = F.linear(torch.tanh(F.linear(z, self.p("critic.w1"), self.p("critic.b1"))), self.p("critic.w2"),
                     self.p("critic.b2"))
        return mu, v.squeeze(-1)

    def update_normaliser(self, feats, present):
        """Mean / variance of the raw agent rows of a rollout (present agents only), merged into the running
        statistics (Chan et al.), as the trainer keeps its normaliser."""
        od, na = self.od, self.na
        f = feats.reshape(-1, na, feats.shape[-1] // na)
        raw = torch.cat([f[:, :, 7:7 + od], f[:, :, 1:7]], dim=-1)[present]
        n = float(raw.shape[0])
        if n == 0:
            return
        bm, bv = raw.mean(0), raw.var(0, unbiased=False)
        tot = self.count + n
        delta = bm - self.mean
        self.mean += delta * n / tot
        self.var = (self.var * self.count + bv * n + delta ** 2 * self.count * n / tot) / tot
        self.count = tot

    def export(self, path, env):
        tensors = {}
        for name, shape in self.shapes.items():
            if name.startswith("pred."):
                tensors[name] = np.zeros(shape, np.float32)
            elif name == "norm.mean":
                tensors[name] = self.mean.numpy()
            elif name == "norm.var":
                tensors[name] = self.var.numpy()
            else:
                tensors[name] = self.p(name).detach().numpy()
        dtppo.save_checkpoint(path, tensors, self.cfg, env.decision_hz, env.speed_limit, env.action_mapping,
                              config=env, extra={"trained_by": "examples/ppo_mlp.py"})


def main(argv=None):
    args = parse_args(argv)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    os.makedirs(args.out, exist_ok=True)
    overrides = [f"sim.map.train=[{', '.join([args.map] * args.envs)}]"] + args.set
    env = dtppo.ParallelEnv(config=args.config, overrides=overrides, threads=args.env_threads, auto_reset=True)
    if env.action_mapping != "per_axis":
        sys.exit("ppo_mlp.py trains per_axis actions (a[3] unused): set sim.action_mapping=per_axis")
    B, N, FD = env.num_envs, env.drones, env.feature_dim
    M = B * N
    T = args.rollout_steps or env.max_decision_steps
    model_cfg = dtppo.model_config("quick", encoder="mlp", obs_dim=env.obs_dim)
    agent = MlpPolicy(model_cfg, args.init_log_std)
    opt = torch.optim.Adam(agent.parameters(), lr=args.lr, eps=1e-5)
    print(f"ppo_mlp: {B} envs x {N} drones on {args.map}, {T} decisions per rollout, {args.updates} updates",
          file=sys.stderr)

    feats_buf = torch.zeros(T, M, FD, dtype=torch.float64)
    act_buf = torch.zeros(T, M, 3)
    logp_buf = torch.zeros(T, M)
    rew_buf = torch.zeros(T, M)
    done_buf = torch.zeros(T, M)
    val_buf = torch.zeros(T, M)
    live_buf = torch.zeros(T, M, dtype=torch.bool)
    metrics = open(os.path.join(args.out, "metrics.csv"), "w")
    metrics.write("update,env_steps,seconds,episodes,success_rate,collision_free_success_rate,mean_reward\n")

    obs = torch.from_numpy(env.reset_batch(seed=args.seed).reshape(M, FD).copy())
    live = torch.ones(M, dtype=torch.bool)  # crashed drones sit out the rest of their episode
    t0 = time.time()
    env_steps = 0
    success = cf_success = 0.0
    for update in range(1, args.updates + 1):
        for g in opt.param_groups:
            g["lr"] = args.lr * (1.0 - (update - 1) / args.updates)
        ep_succ, ep_cf, ep_rew, n_eps = [], [], [], 0
        with torch.no_grad():
            for t in range(T):
                feats_buf[t] = obs
                live_buf[t] = live
                mu, v = agent(obs)
                std = agent.p("actor.log_std")[:3].exp()
                a3 = mu[:, :3] + std * torch.randn(M, 3)
                logp = torch.distributions.Normal(mu[:, :3], std).log_prob(a3).sum(-1)
                act = torch.cat([a3, mu[:, 3:]], dim=-1).clamp(-1, 1).double()
                nobs, r, term, trunc, info = env.step_batch(act.numpy().reshape(B, N, 4))
                env_steps += int(live.sum())
                r = torch.from_numpy(r.reshape(M).copy()).float()
                term_t = torch.from_numpy(term.reshape(M).copy())
                trunc_t = torch.from_numpy(trunc.reshape(M).copy())
                ended = np.repeat(info["episode_ended"], N)
                if trunc_t.any():  # bootstrap the time limit from the state the episode ended in
                    fin = torch.from_numpy(info["final_observations"].reshape(M, FD).copy())
                    _, vf = agent(fin)
                    r = r + args.gamma * vf * trunc_t.float()
                act_buf[t], logp_buf[t], rew_buf[t], val_buf[t] = a3, logp, r, v
                done = term_t | trunc_t | torch.from_numpy(ended)
                done_buf[t] = done.float()
                for b in np.nonzero(info["episode_ended"])[0]:
                    m = env.episode_metrics(b)
                    ep_succ.append(m["success_rate"])
                    ep_cf.append(m["collision_free_success_rate"])
                    ep_rew.append(m["mean_reward"])
                    n_eps += 1
                live = (live & ~term_t) | torch.from_numpy(ended)
                obs = torch.from_numpy(nobs.reshape(M, FD).copy())
            _, next_v = agent(obs)
        # GAE over each drone's stream (a done step cuts the chain; inactive steps carry no sample).
        adv = torch.zeros(T, M)
        last = torch.zeros(M)
        for t in reversed(range(T)):
            nv = next_v if t == T - 1 else val_buf[t + 1]
            nonterm = 1.0 - done_buf[t]
            delta = rew_buf[t] + args.gamma * nv * nonterm - val_buf[t]
            last = delta + args.gamma * args.gae_lambda * nonterm * last
            adv[t] = last
        ret = adv + val_buf
        mask = live_buf.reshape(-1)
        bf = feats_buf.reshape(T * M, FD)[mask]
        ba, blp, badv, bret = (x.reshape(T * M, *x.shape[2:])[mask] for x in (act_buf, logp_buf, adv, ret))
        n = bf.shape[0]
        mb = max(1, n // args.minibatches)
        for _ in range(args.epochs):
            perm = torch.randperm(n)
            for i in range(0, n - mb + 1, mb):
                idx = perm[i:i + mb]
                mu, v = agent(bf[idx])
                std = agent.p("actor.log_std")[:3].exp()
                dist = torch.distributions.Normal(mu[:, :3], std)
                ratio = (dist.log_prob(ba[idx]).sum(-1) - blp[idx]).exp()
                a = badv[idx]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg = torch.max(-a * ratio, -a * ratio.clamp(1 - args.clip, 1 + args.clip)).mean()
                vl = 0.5 * ((v - bret[idx]) ** 2).mean()
                ent = dist.entropy().sum(-1).mean()
                loss = pg + args.vf_coef * vl - args.ent_coef * ent
                opt.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                opt.step()
        # The normaliser follows the data after the update (the rollout's log-probs used the old one).
        agent.update_normaliser(bf, bf.view(bf.shape[0], agent.na, -1)[:, :, 0] > 0.5)
        secs = time.time() - t0
        if ep_succ:
            success, cf_success = float(np.mean(ep_succ)), float(np.mean(ep_cf))
        metrics.write(f"{update},{env_steps},{secs:.1f},{n_eps},{success:.4f},{cf_success:.4f},"
                      f"{np.mean(ep_rew) if ep_rew else float('nan'):.4f}\n")
        metrics.flush()
        print(f"update {update:4d}  env steps {env_steps:8d}  {secs:7.1f} s  success {success:.2f}  "
              f"collision-free {cf_success:.2f}", file=sys.stderr)
        if args.max_minutes and secs > 60 * args.max_minutes:
            break
    ckpt = os.path.join(args.out, "checkpoint.safetensors")
    blob = os.path.join(args.out, "policy.blob")
    agent.export(ckpt, env)
    r = dtppo.convert(ckpt, blob)
    print(f"ppo_mlp: wrote {ckpt} and {blob} ({r['bytes']} bytes)", file=sys.stderr)
    print(json.dumps({"updates": update, "env_steps": env_steps, "seconds": round(time.time() - t0, 1),
                      "success_rate": success, "collision_free_success_rate": cf_success, "blob": blob}))
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
