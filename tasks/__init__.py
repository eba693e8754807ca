"""Problem domains, each one module with its spec (``gandi_tasks.spec``: its keys, builder and
figure layout), registered when the module is imported. Nothing here knows about learning:
domains make instances and data, and judge actions or samples."""
