"""Renderers (kind ``render``); ``render=none`` is the only one until the render issue lands."""
