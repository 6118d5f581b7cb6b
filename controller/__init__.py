"""The paper's adaptive quaternion attitude controller (pure algorithm modules) and the
vehicle process that flies it over the HIL link."""
