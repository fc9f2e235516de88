"""Deciding: the decision maker and its forecasts (predictive or blind), the close search, which
questions to offer, and how a search breaks ties. Imports the engine and the world model only."""
