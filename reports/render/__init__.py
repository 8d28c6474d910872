"""Rendering: the document model (Markdown, HTML), figures, atomic report folders."""
