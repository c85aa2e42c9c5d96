"""The Hub model card of an ATS library."""

from __future__ import annotations

import numpy as np
from huggingface_hub import ModelCard, ModelCardData

from lerobot_ats.policy.configuration_ats import ATSConfig
from lerobot_ats.policy.library import TaskLibrary


def router_training_accuracy(library: TaskLibrary) -> float | None:
    """Accuracy of the router on the instructions it learned (``None`` if it learned none)."""
    router = library.router
    pairs = [(text, task) for task in router.tasks for text in router.task_instructions.get(task, [])]
    if not pairs:
        return None
    if router.can_learn:  # the pooled features are stored: no need to run the encoder again
        features = np.vstack([router.task_features[task] for task in router.tasks])
        labels = np.concatenate(
            [np.full(len(router.task_features[t]), i) for i, t in enumerate(router.tasks)]
        )
        return float(np.mean((router.expand(features) @ router.weights).argmax(axis=1) == labels))
    return router.accuracy([t for t, _ in pairs], [k for _, k in pairs])


def library_model_card(library: TaskLibrary, config: ATSConfig) -> ModelCard:
    """Tasks, expert types and sizes, instruction counts and router accuracy, with usage."""
    router = library.router
    rows = [
        f"| `{task.name}` | {task.policy_type} | {task.parameters / 1e6:.2f} M | "
        f"{len(router.task_instructions.get(task.name, []))} | "
        + (
            f"`{task.source.repo_id}`@{task.source.revision or 'main'}"
            if task.source and task.source.repo_id
            else "inside"
        )
        + " |"
        for task in library.tasks.values()
    ]
    accuracy = router_training_accuracy(library)
    accuracy_text = "n/a" if accuracy is None else f"{100 * accuracy:.2f} %"
    types = sorted({task.policy_type for task in library.tasks.values()})
    data = ModelCardData(
        license=config.license or "apache-2.0",
        library_name="lerobot",
        pipeline_tag="robotics",
        tags=sorted({"robotics", "lerobot", "ats", "continual-learning", *types, *(config.tags or [])}),
    )
    body = f"""
# ATS task library ({len(library.tasks)} tasks)

An [Analytic Task Scheduler](https://github.com/huggingface/lerobot) library made with `lerobot-ats`: one
LeRobot policy per task behind an analytic (recursive least squares) language router. Each instruction
goes to its task's expert; new tasks are added without touching the old experts.

| task | expert type | parameters | router instructions | expert stored |
|---|---|---|---|---|
{chr(10).join(rows)}

- Router: `{router.encoder.name_or_path}` features, expansion d_e = {router.expansion.expansion_dim},
  gamma = {router.gamma}, rejection threshold {router.threshold}; accuracy on its training
  instructions: {accuracy_text}.
- Unknown instructions: `on_unknown = {config.on_unknown}`.

## Use

```bash
pip install lerobot_policy_ats
lerobot-eval --policy.path=REPO_ID --env.type=...
```

```python
from lerobot_ats import ATSPolicy

policy = ATSPolicy.from_pretrained("REPO_ID")
```
"""
    return ModelCard(f"---\n{data.to_yaml()}\n---\n{body}")
