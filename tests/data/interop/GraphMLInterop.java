// What the JVM graph libraries make of a GraphML file (tests/test_graphml_libraries.py runs it with the jars of
// JGraphT's jgrapht-io and TinkerPop's tinkergraph-gremlin, fetched by Maven):
//   java -cp JARS GraphMLInterop.java FILE
// prints one JSON object per line, one per reader: {"reader": ..., "error": ...} when the reader refuses the file,
// else {"reader": ..., "vertices": {ID: {NAME: VALUE}}, "edges": [[SOURCE, TARGET, {NAME: VALUE}]],
// "graph": [[NAME, VALUE], ...]} (graph attributes in the order the reader reports them; values as strings).
import org.apache.tinkerpop.gremlin.structure.Edge;
import org.apache.tinkerpop.gremlin.structure.Vertex;
import org.apache.tinkerpop.gremlin.structure.io.graphml.GraphMLReader;
import org.apache.tinkerpop.gremlin.tinkergraph.structure.TinkerGraph;
import org.jgrapht.Graph;
import org.jgrapht.graph.DefaultEdge;
import org.jgrapht.graph.builder.GraphTypeBuilder;
import org.jgrapht.nio.BaseEventDrivenImporter;
import org.jgrapht.nio.GraphImporter;
import org.jgrapht.nio.graphml.GraphMLImporter;
import org.jgrapht.nio.graphml.SimpleGraphMLImporter;

import java.io.File;
import java.io.FileInputStream;
import java.io.InputStream;
import java.util.ArrayList;
import java.util.IdentityHashMap;
import java.util.LinkedHashMap;
import java.util.List;
import java.util.Map;

public class GraphMLInterop {
    static String q(Object o) {
        String s = String.valueOf(o);
        StringBuilder b = new StringBuilder("\"");
        for (char c : s.toCharArray()) {
            if (c == '"' || c == '\\') b.append('\\').append(c);
            else if (c < 0x20) b.append(String.format("\\u%04x", (int) c));
            else b.append(c);
        }
        return b.append('"').toString();
    }

    static String obj(Map<String, String> m) {
        StringBuilder b = new StringBuilder("{");
        for (Map.Entry<String, String> e : m.entrySet()) {
            if (b.length() > 1) b.append(',');
            b.append(q(e.getKey())).append(':').append(q(e.getValue()));
        }
        return b.append('}').toString();
    }

    static void print(String reader, Map<String, Map<String, String>> vertices, List<String[]> ends,
                      List<Map<String, String>> edgeAttrs, List<String[]> graph) {
        StringBuilder b = new StringBuilder("{\"reader\":").append(q(reader)).append(",\"vertices\":{");
        boolean first = true;
        for (Map.Entry<String, Map<String, String>> v : vertices.entrySet()) {
            if (!first) b.append(',');
            first = false;
            b.append(q(v.getKey())).append(':').append(obj(v.getValue()));
        }
        b.append("},\"edges\":[");
        for (int i = 0; i < ends.size(); i++) {
            if (i > 0) b.append(',');
            b.append('[').append(q(ends.get(i)[0])).append(',').append(q(ends.get(i)[1])).append(',')
                    .append(obj(edgeAttrs.get(i))).append(']');
        }
        b.append("],\"graph\":[");
        for (int i = 0; i < graph.size(); i++) {
            if (i > 0) b.append(',');
            b.append('[').append(q(graph.get(i)[0])).append(',').append(q(graph.get(i)[1])).append(']');
        }
        System.out.println(b.append("]}"));
    }

    static void error(String reader, Exception e) {
        StringBuilder why = new StringBuilder();
        for (Throwable t = e; t != null; t = t.getCause() == t ? null : t.getCause()) {
            if (why.length() > 0) why.append(" <- ");
            why.append(t.getClass().getSimpleName()).append(": ").append(t.getMessage());
        }
        System.out.println("{\"reader\":" + q(reader) + ",\"error\":" + q(why) + "}");
    }

    static Graph<String, DefaultEdge> pseudograph() {
        return GraphTypeBuilder.<String, DefaultEdge>undirected().allowingMultipleEdges(true).allowingSelfLoops(true)
                .vertexClass(String.class).edgeClass(DefaultEdge.class).buildGraph();
    }

    /** Every attribute the importer reports, kept by its consumers. */
    static <I extends BaseEventDrivenImporter<String, DefaultEdge> & GraphImporter<String, DefaultEdge>> I keepAttributes(
            I imp, Map<String, Map<String, String>> vattrs, Map<DefaultEdge, Map<String, String>> eattrs,
            List<String[]> graph) {
        imp.addVertexAttributeConsumer((p, a) -> vattrs.computeIfAbsent(p.getFirst(), k -> new LinkedHashMap<>())
                .put(p.getSecond(), a.getValue()));
        imp.addEdgeAttributeConsumer((p, a) -> eattrs.computeIfAbsent(p.getFirst(), k -> new LinkedHashMap<>())
                .put(p.getSecond(), a.getValue()));
        imp.addGraphAttributeConsumer((n, a) -> graph.add(new String[]{n, a.getValue()}));
        return imp;
    }

    /** JGraphT's importers: vertices made from their GraphML ids, every attribute kept by its consumers. */
    static void jgrapht(String reader, File file) {
        Graph<String, DefaultEdge> g = pseudograph();
        Map<String, Map<String, String>> vattrs = new LinkedHashMap<>();
        Map<DefaultEdge, Map<String, String>> eattrs = new IdentityHashMap<>();
        List<String[]> graph = new ArrayList<>();
        try {
            if (reader.equals("jgrapht")) {
                GraphMLImporter<String, DefaultEdge> imp = new GraphMLImporter<>();
                imp.setVertexFactory(id -> id);
                keepAttributes(imp, vattrs, eattrs, graph).importGraph(g, file);
            } else {
                SimpleGraphMLImporter<String, DefaultEdge> imp = new SimpleGraphMLImporter<>();
                imp.setVertexFactory(id -> id);
                keepAttributes(imp, vattrs, eattrs, graph).importGraph(g, file);
            }
        } catch (Exception e) {
            error(reader, e);
            return;
        }
        Map<String, Map<String, String>> vertices = new LinkedHashMap<>();
        for (String v : g.vertexSet()) vertices.put(v, vattrs.getOrDefault(v, new LinkedHashMap<>()));
        List<String[]> ends = new ArrayList<>();
        List<Map<String, String>> edgeAttrs = new ArrayList<>();
        for (DefaultEdge e : g.edgeSet()) {
            ends.add(new String[]{g.getEdgeSource(e), g.getEdgeTarget(e)});
            Map<String, String> attrs = new LinkedHashMap<>(eattrs.getOrDefault(e, new LinkedHashMap<>()));
            attrs.remove("source");  // JGraphT reports the edge's ends (and its id) as attributes too
            attrs.remove("target");
            attrs.remove("id");
            edgeAttrs.add(attrs);
        }
        print(reader, vertices, ends, edgeAttrs, graph);
    }

    /** TinkerPop's GraphMLReader into a TinkerGraph (which keeps the GraphML ids as vertex ids). */
    static void tinkerpop(File file) {
        TinkerGraph g = TinkerGraph.open();
        try (InputStream in = new FileInputStream(file)) {
            GraphMLReader.build().create().readGraph(in, g);
        } catch (Exception e) {
            error("tinkerpop", e);
            return;
        }
        Map<String, Map<String, String>> vertices = new LinkedHashMap<>();
        g.vertices().forEachRemaining(v -> {
            Map<String, String> attrs = new LinkedHashMap<>();
            v.properties().forEachRemaining(p -> attrs.put(p.key(), String.valueOf(p.value())));
            vertices.put(String.valueOf(v.id()), attrs);
        });
        List<String[]> ends = new ArrayList<>();
        List<Map<String, String>> edgeAttrs = new ArrayList<>();
        g.edges().forEachRemaining(e -> {
            ends.add(new String[]{String.valueOf(e.outVertex().id()), String.valueOf(e.inVertex().id())});
            Map<String, String> attrs = new LinkedHashMap<>();
            e.properties().forEachRemaining(p -> attrs.put(p.key(), String.valueOf(p.value())));
            edgeAttrs.add(attrs);
        });
        List<String[]> graph = new ArrayList<>();
        for (String k : g.variables().keys()) graph.add(new String[]{k, String.valueOf(g.variables().get(k).get())});
        print("tinkerpop", vertices, ends, edgeAttrs, graph);
    }

    public static void main(String[] args) {
        File file = new File(args[0]);
        jgrapht("jgrapht", file);
        jgrapht("jgrapht-simple", file);
        tinkerpop(file);
    }
}
