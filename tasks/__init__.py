"""Problem domains. Nothing here knows about learning: domains make instances and data,
and judge actions or samples."""
